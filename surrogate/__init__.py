"""dray.surrogate: features, gradient-boosted and MLP regressors, validation, ONNX export.

Built in a later issue (see the project's issue list); it reads datasets only
and never runs the simulator directly.
"""

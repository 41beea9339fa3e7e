"""dray.surrogate: features, gradient-boosted and MLP regressors, validation, ONNX export, predict.

    from dray.surrogate.predict import predict      # onnxruntime only
    from dray.surrogate.train import train          # lightgbm, torch, onnx

It reads datasets only and never runs the simulator to train (``--compare-physics``
in predict runs it for comparison).
"""

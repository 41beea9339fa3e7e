"""dray.models: the shipped ONNX surrogate models and their model cards (package data)."""

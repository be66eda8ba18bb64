"""Deployment: the whole detector as one ONNX graph, and running that graph with onnxruntime.

``graph.py`` (the network as a function of image, K and cam_from_ground),
``onnx_export.py`` (``sgv3d export-onnx``: export, metadata, self-check),
``onnx_detector.py`` (``Detector.from_onnx``), ``extra.py`` (the optional ``[onnx]`` extra).
"""

"""The optional ``[onnx]`` extra: onnx, onnxruntime and onnxscript (torch's ONNX exporter).

Importing this package needs none of them; the functions below import them on use and
say which extra to install when one is missing.
"""
from __future__ import annotations

import importlib
from types import ModuleType

INSTALL_HINT = "pip install 'sgv3d[onnx]'"


class OnnxUnavailable(ImportError):
    """A package of the ``[onnx]`` extra is not installed."""


def require(*names: str, purpose: str) -> list[ModuleType]:
    """Import ``names`` or raise OnnxUnavailable naming the missing one and the extra.

    >>> [m.__name__ for m in require("json", purpose="a doctest")]
    ['json']
    """
    modules = []
    for name in names:
        try:
            modules.append(importlib.import_module(name))
        except ImportError:
            raise OnnxUnavailable(f"{purpose} needs the Python package {name!r}, which is not installed: "
                                  f"{INSTALL_HINT}") from None
    return modules


def onnxruntime() -> ModuleType:
    """The ``onnxruntime`` module (running an exported model)."""
    return require("onnxruntime", purpose="running an ONNX model")[0]

"""scone-py: predictive neuromusculoskeletal simulation in the style of SCONE, on MuJoCo.

The Python API (``scone_py.api``): ``load``, ``parameters``, ``evaluate``, ``optimize``.
"""
__version__ = "0.1.0"

from scone_py.api import Evaluation, evaluate, load, optimize, parameters  # noqa: E402

__all__ = ["Evaluation", "evaluate", "load", "optimize", "parameters", "__version__"]

"""modaltool: experimental modal analysis and vibration-control design.

Every command of the ``modaltool`` CLI is one call here (``import modaltool as mt``).
Heavy dependencies (scipy, h5py, matplotlib) are imported inside the functions that need them.
"""
from __future__ import annotations

__version__ = "0.1.0"

from .capture import Capture, Channel  # noqa: E402
from .errors import (  # noqa: E402
    DataQualityWarning,
    FitError,
    HitRejectedWarning,
    InputError,
    LowCoherenceWarning,
    ModaltoolError,
)
from .frf import FRFSet  # noqa: E402
from .modal import ModalModel, Mode, mac, mpc, synthesize  # noqa: E402

__all__ = [
    "__version__",
    "Capture",
    "Channel",
    "FRFSet",
    "Mode",
    "ModalModel",
    "mac",
    "mpc",
    "synthesize",
    "ModaltoolError",
    "InputError",
    "FitError",
    "DataQualityWarning",
    "LowCoherenceWarning",
    "HitRejectedWarning",
]

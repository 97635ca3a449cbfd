"""Parameters of the sensing pipeline (chapter 2 and section 3.6).

``SensingConfig`` lives in :mod:`mhmap.config` (so that it is part of ``MhmapConfig`` and of every
run's recorded configuration); it is re-exported here for the sensing modules.
"""
from ..config import RASTERIZERS, SensingConfig

__all__ = ["RASTERIZERS", "SensingConfig"]

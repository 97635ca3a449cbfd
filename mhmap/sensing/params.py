"""Parameters of the sensing pipeline (chapter 2 and section 3.6).

``SensingConfig`` bundles the robot and posture-image configs of :mod:`mhmap.config` with the
parameters of the medial-axis and feature stages that the dissertation leaves implicit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..config import MhmapConfig, PostureImageConfig, RobotConfig

RASTERIZERS = ("numba", "numpy", "opencv")


@dataclass(frozen=True)
class SensingConfig:
    robot: RobotConfig = field(default_factory=RobotConfig)
    posture: PostureImageConfig = field(default_factory=PostureImageConfig)
    raster: str = "numba"               # posture-image rasterizer: numba | numpy | opencv
    stabilize: bool = False             # reference stabilization of the origin (2.5.2)
    # medial axis (2.4.3)
    min_branch: float = 0.15            # a leaf branch is real if it protrudes this far past the
                                        # inscribed disc at its branch point [m]
    smooth_sigma: float = 0.025         # B-spline smoothing: expected rms pixel jitter [m] in swept space
    thin_sigma: float = 0.12            # ... where the hull is only the body (anchored, unswept) [m]
    spacing: float = 0.05               # resampling step of spatial curves [m]
    tip_window: float = 0.3             # arc length over which tip tangents are averaged [m]
    max_extrapolation: float = 3.0      # cap on tip extrapolation [m]
    # features (3.6)
    bloom_ratio: float = 1.4            # swelling ratio (width / nominal width) that fires a bloom
    arch_ratio: float = 1.4             # same, for an internal swelling (arch)
    tip_zone: float = 1.5               # arc length from a curve end counted as "the tip" [m]
    bend_window: float = 0.5            # half window of the turning-angle test [m]
    bend_angle: float = math.radians(35.0)
    feature_merge: float = 0.3          # features of one kind closer than this are merged [m]

    def __post_init__(self):
        if self.raster not in RASTERIZERS:
            raise ValueError(f"SensingConfig.raster must be one of {RASTERIZERS}, got {self.raster!r}")
        for name in ("min_branch", "smooth_sigma", "spacing", "tip_window", "bend_window"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SensingConfig.{name} must be positive, got {getattr(self, name)!r}")

    @classmethod
    def from_any(cls, cfg=None) -> "SensingConfig":
        """Accept ``None``, a ``SensingConfig`` or the project-wide ``MhmapConfig``."""
        if cfg is None:
            return cls()
        if isinstance(cfg, SensingConfig):
            return cfg
        if isinstance(cfg, MhmapConfig):
            return cls(robot=cfg.robot, posture=cfg.posture)
        raise TypeError(f"expected SensingConfig or MhmapConfig, got {type(cfg).__name__}")

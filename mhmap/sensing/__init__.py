"""mhmap.sensing — sensing space (chapter 2) and spatial features (section 3.6).

``SpatialSensor(cfg).process(node_record) -> SensedNode`` runs the whole chain:
posture image → alpha hull → medial axis → spatial curves → features.
"""
from .params import SensingConfig
from .posture_image import Grid, PostureImage, SensingError, posture_image, snapshot_rectangles, stabilize_poses
from .hull import alpha_hull, convex_hull, hull_image
from .medial_axis import MedialAxis, SpatialCurve, medial_axis, spatial_curves
from .features import Feature, detect_features
from .pipeline import SensedNode, SpatialSensor

__all__ = ["SensingConfig", "Grid", "PostureImage", "SensingError", "posture_image", "snapshot_rectangles",
           "stabilize_poses", "alpha_hull", "convex_hull", "hull_image", "MedialAxis", "SpatialCurve", "medial_axis",
           "spatial_curves", "Feature", "detect_features", "SensedNode", "SpatialSensor"]

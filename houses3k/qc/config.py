"""Settings and per-house result of the texture QC.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class QCConfig:
    """Texture QC settings."""

    width: int = field(default=640, metadata={"help": "rendered view width (px)"})
    height: int = field(default=480, metadata={"help": "rendered view height (px)"})
    azimuths: int = field(default=36, metadata={"help": "views per ring"})
    elevations_deg: tuple[float, ...] = field(default=(12.0, 30.0, 50.0), metadata={"help": "ring elevations"})
    # farther views keep two walls of a plain box in shared sight around its corners, where closer
    # ones stalled the mapping; the larger image gives back the pixels per metre they lose
    distance_factor: float = field(
        default=0.75,
        metadata={"help": "camera distance as a multiple of the framing distance"})
    max_features: int = field(default=4096, metadata={"help": "SIFT features per image"})
    first_octave: int = field(
        default=-1,
        metadata={"help": "SIFT's first octave: -1 doubles the image first (COLMAP's default), 0 starts at the "
                          "rendered size"})
    upright: bool = field(default=False, metadata={"help": "SIFT without orientation: the QC cameras never roll"})
    neighbours: int = field(
        default=2,
        metadata={"help": "each view is matched with the views up to this many azimuth steps ahead, at every "
                          "elevation (the circle closes)"})
    min_pose_inliers: int = field(default=15, metadata={"help": "2D-3D inliers a view needs to register (COLMAP: 30)"})
    min_pose_inlier_ratio: float = field(
        default=0.1,
        metadata={"help": "share of a view's 2D-3D matches that must be inliers (COLMAP: 0.25); the camera-error "
                          "check catches a wrong pose"})
    max_runtime_s: float = field(default=120.0, metadata={"help": "cap on incremental mapping (s)"})
    min_registered: float = field(default=0.9, metadata={"help": "share of views that must register"})
    max_camera_error: float = field(
        default=0.02,
        metadata={"help": "mean camera-centre error after alignment, as a share of the camera distance"})
    coverage_threshold_m: float = field(
        default=0.25,
        metadata={"help": "GT point covered if an aligned SfM point is this close (m)"})
    min_coverage: float = field(default=0.3, metadata={"help": "share of GT points that must be covered"})
    supersample: int = field(default=2, metadata={"help": "anti-aliasing of the renders"})

    @property
    def n_views(self) -> int:
        return self.azimuths * len(self.elevations_deg)


@dataclass
class QCResult:
    house: str
    registered: int
    views: int
    points: int
    reprojection_error_px: float
    camera_error: float
    sfm_coverage: float
    passed: bool
    seconds: float
    detail: float = 1.0
    variant: int = 0
    contrast: float = 0.0
    tries: int = 1
    failure: str = ""


def texture_tag(detail: float, variant: int, contrast: float) -> str:
    """File-name tag of a texture setting, e.g. ``d1.6_v1_c1``."""
    return f"d{detail:g}_v{variant}" + (f"_c{contrast:g}" if contrast else "")

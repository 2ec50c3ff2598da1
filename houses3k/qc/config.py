"""Settings and per-house result of the texture QC.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from groundwork.options import option

MATCHING = ("neighbours", "exhaustive")
#: The fields that judge the figures but do not shape them: cached results are judged again
#: under the thresholds in force, not run again.
THRESHOLDS = ("min_registered", "max_camera_error", "min_coverage", "max_repetition")


@dataclass
class QCConfig:
    """Texture QC settings."""

    width: int = option(640, "rendered view width (px)")
    height: int = option(480, "rendered view height (px)")
    azimuths: int = option(36, "views per ring")
    elevations_deg: tuple[float, ...] = option((12.0, 30.0, 50.0), "ring elevations")
    # farther views keep two walls of a plain box in shared sight around its corners, where closer
    # ones stalled the mapping; the larger image gives back the pixels per metre they lose
    distance_factor: float = option(0.75, "camera distance as a multiple of the framing distance")
    max_features: int = option(4096, "SIFT features per image")
    # the image doubled first (-1, COLMAP's default) finds many more points, and a house whose atlas
    # is one patch tiled, or a quarter of its contrast, then reconstructs: known-bad textures pass.
    # From the rendered size they fail, and extraction is several times cheaper (docs/qc.md)
    first_octave: int = option(0, "SIFT's first octave: 0 starts at the rendered size, -1 doubles the image first "
                               "(COLMAP's default)")
    upright: bool = option(False, "SIFT without orientation: the QC cameras never roll")
    matching: str = option("neighbours", "which view pairs are matched: neighbours (along the path, see "
                           "--neighbours) or exhaustive (every pair, as COLMAP's exhaustive matcher)",
                           choices=MATCHING)
    neighbours: int = option(2, "each view is matched with the views up to this many azimuth steps ahead, at every "
                             "elevation (the circle closes)")
    min_pose_inliers: int = option(15, "2D-3D inliers a view needs to register (COLMAP: 30)")
    min_pose_inlier_ratio: float = option(0.1, "share of a view's 2D-3D matches that must be inliers (COLMAP: 0.25); "
                                          "the camera-error check catches a wrong pose")
    max_runtime_s: float = option(120.0, "cap on incremental mapping (s)")
    # the thresholds sit between the generated houses and the known-bad controls (houses3k qc
    # --controls), as far from both as they can be: docs/qc.md has the figures
    min_registered: float = option(0.55, "share of views that must register")
    max_camera_error: float = option(0.02, "mean camera-centre error after alignment, as a share of the camera "
                                     "distance")
    coverage_threshold_m: float = option(0.25, "GT point covered if an aligned SfM point is this close (m)")
    min_coverage: float = option(0.1, "share of GT points that must be covered")
    max_repetition: float = option(0.85, "largest correlation of the atlas's fine detail with itself at a shift of "
                                   "0.3-4 m that a texture may have (1: a copy; houses3k.qc.repetition)")
    wrong_pair_deg: float = option(20.0, "a verified pair whose estimated relative rotation is this far from the "
                                   "true one (deg) relates its views wrongly (reported, not a criterion)")
    supersample: int = option(2, "anti-aliasing of the renders")

    def __post_init__(self):
        if self.matching not in MATCHING:
            raise ValueError(f"QC matching {self.matching!r}: must be one of {', '.join(MATCHING)}")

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
    control: str = ""                 # the control's name (houses3k.qc.controls), "" for the house itself
    verified_pairs: int = 0
    wrong_pair_share: float = 0.0
    rejected_match_share: float = 0.0
    phase_seconds: dict[str, float] = field(default_factory=dict)   # render, extract, match, map, texture
    repetition: float = 0.0           # houses3k.qc.repetition: 1 for a texture that is a copy of itself shifted
    repetition_shift_m: list[float] = field(default_factory=list)   # (dy, dx) where it was found


def texture_tag(detail: float, variant: int, contrast: float) -> str:
    """File-name tag of a texture setting, e.g. ``d1.6_v1_c1``."""
    return f"d{detail:g}_v{variant}" + (f"_c{contrast:g}" if contrast else "")

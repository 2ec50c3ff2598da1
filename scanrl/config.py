"""Environment settings. Every default is the paper's (see the reference facts); every number is
a field, so a setup is a config, not code."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from groundwork.options import from_dict, option
from houses3k.model.ids import parse_house_id
from houses3k.render.camera import Camera
from scanrl.limits import TRAIN_STEPS
from scanrl.recon.tsdf import TSDFConfig


def default_store_dir() -> Path:
    """Where built targets are kept (:mod:`scanrl.target_store`): ``$SCANRL_CACHE/targets``, else
    ``~/.cache/scanrl/targets``."""
    root = os.environ.get("SCANRL_CACHE") or Path.home() / ".cache" / "scanrl"
    return Path(root) / "targets"


@dataclass
class EnvConfig:
    """Scan-RL environment settings. Angles in degrees, distances in scene units: the paper's frame, in
    which every target is scaled to fit a sphere of ``scene_radius`` units (a unit's length in metres
    depends on the target: ``info["scale"]`` is units per metre)."""

    action_space: str = option("discrete", "discrete (6 actions) or continuous (d_az, d_el, d_dist)")
    azimuth_step_deg: float = option(45.0, "discrete azimuth step (45 or 22.5)")
    elevation_levels_deg: tuple[float, ...] = option((10.0, 45.0, 80.0), "discrete elevation levels (multi-house: "
                                                     "10/45/80; single-house: 20/45/70)")
    distance_levels: tuple[float, ...] = option((100.0, 125.0, 150.0), "discrete distance levels (3 levels: "
                                                "100/125/150, 2 levels: 100/125)")
    start_azimuth_deg: float = option(0.0, "start azimuth")
    start_elevation_deg: float = option(45.0, "start elevation")
    start_distance: float | None = option(None, "start distance (default: the farthest level / max distance)")
    continuous_range: tuple[float, float, float] = option((45.0, 35.0, 25.0), "continuous action bounds +-(d_az deg, "
                                                          "d_el deg, d_dist units)")
    elevation_range_deg: tuple[float, float] = option((10.0, 80.0), "continuous elevation clamp")
    min_distance: float = option(100.0, "continuous: closest camera distance")
    max_distance: float = option(150.0, "continuous: farthest camera distance (125 or 150)")
    image_size: int = option(84, "observation side in pixels")
    frame_stack: int = option(6, "frames in an observation: the current one and the previous 5")
    sensor: str = option("gray", "what a frame is (scanrl.sensors): gray (the paper's), depth (no texture needed), "
                         "gray+seen or depth+seen (the oldest frame's place taken by the map of the surface seen)")
    depth_width: int = option(160, "rendered image width (pixels): depth for fusion, RGB resized to the observation")
    depth_height: int = option(120, "rendered image height (pixels)")
    tsdf: TSDFConfig = option(factory=TSDFConfig, help="reconstruction settings")
    coverage_threshold: float = option(2.8, "GT point observed if surface within this distance (units)")
    terminal_coverage: float = option(0.96, "episode ends with the bonus above this coverage (fraction)")
    terminal_coverage_by_batch: tuple[tuple[int, float], ...] = option((), "(batch, fraction) pairs: the terminal "
                                                                       "coverage of houses of those batches, where "
                                                                       "it is not terminal_coverage (a policy "
                                                                       "trained over batches whose terminals differ)")
    k_c: float = option(1.0, "reward per percentage point of new coverage")
    k_x: float = option(0.02, "reward cost per unit of camera movement")
    step_penalty: float = option(2.0, "reward cost per step")
    terminal_bonus: float = option(100.0, "reward on reaching the terminal coverage")
    max_steps: int = option(TRAIN_STEPS, "the env's truncation limit (scanrl.limits: TRAIN_STEPS training, "
                                         "EVAL_STEPS evaluation); under gymnasium.make its TimeLimit's instead")
    scene_radius: float = option(75.0, "targets are scaled to fit a sphere of this radius (units)")
    ground: bool = option(True, "render a grass ground in the observations (never fused)")
    renderer: str = option("raster", "how views find the house: raster (a z-buffer; cheaper than ray casting for the "
                           "env's small views, whose rays outnumber the house's triangles) or embree (ray casting); "
                           "the same hits up to float rounding")
    seed: int = option(0, "dataset seed of the houses")
    texels_per_m: float = option(12.5, "texture density of the houses in the observations: houses built in memory "
                                 "are painted at it, a dataset's textures reduced to it (a 160x120 view resolves no "
                                 "finer)")
    keep_frames: bool = option(False, "keep every (depth, pose) of the episode (for the re-fusion reference)")

    def __post_init__(self) -> None:
        if not isinstance(self.tsdf, TSDFConfig):
            # EnvConfig(**card["env"]) gets the table as a dict, which fails far from here
            raise ValueError(f"EnvConfig: tsdf must be a TSDFConfig, got {type(self.tsdf).__name__}; build a config "
                             "from a dict (a card's env, a TOML table) with EnvConfig.from_dict")

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "env config") -> EnvConfig:
        """The config from its fields as a dict: a TOML ``[env]`` table, a policy card's
        ``env``, or ``dataclasses.asdict`` of one (nested ``tsdf`` table, lists for tuples).
        Fields left out take their defaults. A ConfigError (a ValueError) lists every unknown
        key and every value of the wrong type, naming ``where``."""
        cfg = from_dict(cls, dict(data), where)
        cfg.validate()
        return cfg

    @classmethod
    def from_card(cls, path: str | Path) -> EnvConfig:
        """The env a policy was trained in, from its card (``NAME.json`` beside ``NAME.onnx``,
        written by ``scanrl export`` and ``benchmark generalist``)."""
        p = Path(path)
        if p.suffix == ".onnx":
            p = p.with_suffix(".json")
        try:
            card = json.loads(p.read_text())
        except FileNotFoundError:
            raise FileNotFoundError(f"{p}: no policy card (scanrl export writes one beside the ONNX)") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"{p}: not a policy card (bad JSON: {exc})") from None
        if not isinstance(card, dict) or not isinstance(card.get("env"), dict):
            raise ValueError(f"{p}: the card has no 'env' table")
        return cls.from_dict(card["env"], f"{p} env")

    def validate(self) -> None:
        if self.action_space not in ("discrete", "continuous"):
            raise ValueError(f"action_space must be 'discrete' or 'continuous', got {self.action_space!r}")
        if sorted(self.elevation_levels_deg) != list(self.elevation_levels_deg) or not self.elevation_levels_deg:
            raise ValueError(f"elevation_levels_deg must be increasing, got {self.elevation_levels_deg}")
        if sorted(self.distance_levels) != list(self.distance_levels) or not self.distance_levels:
            raise ValueError(f"distance_levels must be increasing, got {self.distance_levels}")
        if min(self.distance_levels) <= self.scene_radius or self.min_distance <= self.scene_radius:
            raise ValueError("camera distances must exceed scene_radius (the camera would enter the house)")
        from scanrl.sensors import check_sensor, has_seen_map

        check_sensor(self.sensor)
        if has_seen_map(self.sensor) and self.frame_stack < 2:
            raise ValueError(f"sensor {self.sensor} needs frame_stack >= 2 (a frame and the seen map)")
        if self.renderer not in ("raster", "embree"):
            raise ValueError(f"renderer must be 'raster' or 'embree', got {self.renderer!r}")
        if not 0 < self.terminal_coverage <= 1:
            raise ValueError(f"terminal_coverage is a fraction in (0, 1], got {self.terminal_coverage}")
        for pair in self.terminal_coverage_by_batch:
            if (len(pair) != 2 or not isinstance(pair[0], int) or isinstance(pair[0], bool)
                    or not 0 < float(pair[1]) <= 1):
                raise ValueError("terminal_coverage_by_batch takes (batch, fraction in (0, 1]) pairs, "
                                 f"got {pair!r}")

    def terminal_for(self, house: str | None) -> float:
        """The terminal coverage (fraction) of ``house`` (a house id; anything else, such as a
        mesh target's name, takes ``terminal_coverage``)."""
        if self.terminal_coverage_by_batch and house:
            try:
                batch = parse_house_id(house).batch
            except ValueError:
                return self.terminal_coverage
            for b, fraction in self.terminal_coverage_by_batch:
                if b == batch:
                    return float(fraction)
        return self.terminal_coverage

    def depth_camera(self) -> Camera:
        """The env's depth camera: the paper's 90-degree pinhole at ``depth_width`` x ``depth_height``."""
        return Camera().resized(self.depth_width, self.depth_height)

    def start_pose_distance(self) -> float:
        if self.start_distance is not None:
            return float(self.start_distance)
        return float(max(self.distance_levels) if self.action_space == "discrete" else self.max_distance)


def single_house_config(levels: int = 3, azimuth_step_deg: float = 45.0, **kw) -> EnvConfig:
    """The paper's single-house setups: elevations 20/45/70, 2 or 3 distance levels."""
    dist = (100.0, 125.0, 150.0) if levels == 3 else (100.0, 125.0)
    return EnvConfig(elevation_levels_deg=(20.0, 45.0, 70.0), distance_levels=dist,
                     azimuth_step_deg=azimuth_step_deg, **kw)

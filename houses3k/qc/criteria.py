"""The texture QC's pass criteria and their margins.

Each criterion compares one figure of a house's SfM run (:func:`houses3k.qc.sfm.evaluate`), or of
its texture (:mod:`houses3k.qc.repetition`), with a threshold of
:class:`~houses3k.qc.config.QCConfig`. Its *ratio* says how far a figure is from the threshold,
the same way for every criterion: above 1 it passes (by that factor), below 1 it fails. A house
passes when every criterion does, so its slack is its smallest ratio; a control fails when one
criterion does, and fails by the inverse of its smallest ratio. The QC's margins are the smallest
slack of a generated house and the smallest failing factor of a control; the smaller of the two
is the QC's resolving power.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from houses3k.qc.config import QCConfig


@dataclass(frozen=True)
class Criterion:
    """``figure`` (a result key) compared with ``threshold(cfg)``; ``at_least``: the figure must
    be at least the threshold (else at most); ``enabled(cfg)``: whether the criterion is on."""

    name: str
    figure: str
    at_least: bool
    threshold: Callable[[QCConfig], float]
    enabled: Callable[[QCConfig], bool] = lambda cfg: True

    def value(self, result: dict[str, Any], cfg: QCConfig) -> float:
        v = float(result[self.figure])
        return v / cfg.n_views if self.figure == "registered" else v

    def ratio(self, result: dict[str, Any], cfg: QCConfig) -> float:
        """> 1 passes by that factor, < 1 fails by its inverse."""
        v, t = self.value(result, cfg), self.threshold(cfg)
        if not math.isfinite(v):
            return math.inf if self.at_least else 0.0
        if self.at_least:
            return v / t if t > 0 else math.inf
        return t / v if v > 0 else math.inf


CRITERIA: tuple[Criterion, ...] = (
    Criterion("registered views", "registered", True, lambda c: c.min_registered),
    Criterion("camera error", "camera_error", False, lambda c: c.max_camera_error),
    Criterion("SfM coverage", "sfm_coverage", True, lambda c: c.min_coverage),
    Criterion("texture repetition", "repetition", False, lambda c: c.max_repetition),
)


def _fmt(c: Criterion, v: float) -> str:
    return f"{v:.4f}" if c.figure in ("camera_error", "repetition") else f"{v:.1%}"


def criterion_ratios(result: dict[str, Any], cfg: QCConfig) -> dict[str, float]:
    """Each enabled criterion's ratio for one result (a QCResult dict or evaluate's figures)."""
    return {c.name: c.ratio(result, cfg) for c in CRITERIA if c.enabled(cfg)}


def criteria_failures(ev: dict[str, Any], cfg: QCConfig) -> list[str]:
    """The criteria a house's figures fail, one phrase each."""
    out = []
    for c in CRITERIA:
        if c.enabled(cfg) and c.ratio(ev, cfg) < 1.0:
            sign = "<" if c.at_least else ">"
            out.append(f"{c.name} {_fmt(c, c.value(ev, cfg))} {sign} {_fmt(c, c.threshold(cfg))}")
    return out


def judged(result: dict[str, Any], cfg: QCConfig) -> dict[str, Any]:
    """``result`` (a QCResult dict) with ``passed`` and ``failure`` under ``cfg``'s thresholds."""
    reasons = criteria_failures(result, cfg)
    return {**result, "passed": not reasons, "failure": "; ".join(reasons)}


def slack(result: dict[str, Any], cfg: QCConfig) -> tuple[float, str]:
    """The smallest criterion ratio of a result and that criterion's name."""
    ratios = criterion_ratios(result, cfg)
    name = min(ratios, key=ratios.get)
    return ratios[name], name


def margins(houses: list[dict[str, Any]], controls: list[dict[str, Any]], cfg: QCConfig) -> dict[str, Any]:
    """The QC's margins over generated ``houses`` and their ``controls`` (QCResult dicts).

    ``pass``: the smallest slack of a house (> 1 when all pass), with its house and criterion;
    ``fail``: the smallest factor by which a control fails (> 1 when all fail: the inverse of its
    smallest ratio); ``resolving_power``: the smaller of the two; ``houses_passed`` and
    ``controls_failed`` count; ``by_control``: per control, how many failed of how many, and the
    fail factor of the one closest to passing (below 1: it passed). A side with no results is None."""
    out: dict[str, Any] = {"houses": len(houses), "controls": len(controls),
                           "houses_passed": sum(slack(r, cfg)[0] >= 1.0 for r in houses),
                           "controls_failed": sum(slack(r, cfg)[0] < 1.0 for r in controls),
                           "pass": None, "fail": None, "resolving_power": None}
    if houses:
        r = min(houses, key=lambda r: slack(r, cfg)[0])
        s, name = slack(r, cfg)
        out["pass"] = {"factor": s, "house": r["house"], "criterion": name}
    if controls:
        r = max(controls, key=lambda r: slack(r, cfg)[0])
        s, name = slack(r, cfg)
        out["fail"] = {"factor": (1.0 / s) if s > 0 else math.inf, "house": r["house"], "control": r["control"],
                       "criterion": name}
    sides = [out[k]["factor"] for k in ("pass", "fail") if out[k] is not None]
    out["resolving_power"] = min(sides) if sides else None
    out["by_control"] = {}
    for name in dict.fromkeys(r["control"] for r in controls):
        rs = [r for r in controls if r["control"] == name]
        closest = max(rs, key=lambda r: slack(r, cfg)[0])
        s = slack(closest, cfg)[0]
        out["by_control"][name] = {"failed": sum(slack(r, cfg)[0] < 1.0 for r in rs), "total": len(rs),
                                   "fail_factor": (1.0 / s) if s > 0 else math.inf, "closest": closest["house"]}
    return out

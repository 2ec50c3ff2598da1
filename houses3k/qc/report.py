"""The QC's outputs: overlay pictures, the redesign file and the Markdown report.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from groundwork.atomic import atomic_path, write_text
from houses3k.model.ids import parse_house_id, set_key
from houses3k.qc.config import texture_tag
from houses3k.render.camera import Camera


def overlay_picture(sample: Path, points: np.ndarray, pose: np.ndarray, cam: Camera, out: Path,
                    depth: np.ndarray | None = None) -> None:
    """The sample view with the aligned SfM points projected over it (red), side by side.
    With the view's true ``depth`` (H, W), points behind the visible surface (by more than
    2% + 5 cm) are left out: the far side's points would otherwise show through."""
    img = Image.open(sample).convert("RGB")
    arr = np.asarray(img).copy()
    if len(points):
        w2c = np.linalg.inv(pose)
        pc = points @ w2c[:3, :3].T + w2c[:3, 3]
        front = pc[:, 2] > 1e-3
        u = (pc[front, 0] / pc[front, 2] * cam.fx + cam.cx).astype(int)
        v = (pc[front, 1] / pc[front, 2] * cam.fy + cam.cy).astype(int)
        ok = (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
        if depth is not None:
            z = pc[front, 2]
            seen = np.zeros_like(ok)
            seen[ok] = z[ok] <= depth[v[ok], u[ok]] * 1.02 + 0.05
            ok &= seen
        arr[v[ok], u[ok]] = (230, 30, 30)
    side = Image.new("RGB", (cam.width * 2 + 8, cam.height), (255, 255, 255))
    side.paste(img, (0, 0))
    side.paste(Image.fromarray(arr), (cam.width + 8, 0))
    side.save(out)


def redesigns_toml(state: dict[tuple[int, str], Any], final: dict[str, dict[str, Any]], seed: int) -> str:
    """Every set whose textures are not the defaults, in the format of
    ``assets/modules/texture_redesigns.toml``: copying the file there adopts the redesigns, so
    a fresh generation (and a house built in memory) carries the textures that passed. ``state``:
    each (batch, set)'s :class:`~houses3k.qc.campaign.SetTextures`."""
    lines = ["# Texture redesigns adopted from `houses3k qc` (see houses3k/texture/redesigns.py).", ""]
    for (b, s), st in sorted(state.items()):
        if (st.detail, st.variant, st.contrast) == (1.0, 0, 0.0):
            continue
        rs = [r for r in final.values() if parse_house_id(r["house"]).set_key == set_key(b, s)]
        outcome = ", ".join(f"{r['house']} {'passes' if r['passed'] else 'fails'} "
                            f"({r['registered']}/{r['views']} views, {r['sfm_coverage']:.0%} coverage)" for r in rs)
        failed = "; ".join(f"try {i + 1}: " + ", ".join(h["failures"]) for i, h in enumerate(st.history)) \
            or "an earlier QC run"
        now = (st.detail, st.variant, st.contrast)
        # an earlier try's settings, kept because the later ones did worse (also after a resume)
        kept = any((h["detail"], h["variant"], h.get("contrast", 0.0)) == now for h in st.history)
        after = (f"After {st.tries} tries, the best kept (detail {now[0]:g}, variant {now[1]}, "
                 f"contrast {now[2]:g})" if kept else f"After try {st.tries}")
        reason = f"failed: {failed}. {after}: {outcome}".replace('"', "'")
        lines += [f"[{set_key(b, s)}]", f"seed = {seed}", f"detail = {float(st.detail)!r}",
                  f"variant = {int(st.variant)}", f"contrast = {float(st.contrast)!r}",
                  f"tries = {int(st.tries)}", f'reason = "{reason}"', ""]
    return "\n".join(lines)


def report_markdown(report: dict[str, Any], picture_ext: str = "png", pictures_per_batch: int | None = None) -> str:
    """The report as Markdown: a table per batch with sample pictures (every other house's, or
    the first ``pictures_per_batch``), then each redesigned set before and after. Pictures are
    linked as ``pictures/HOUSE_TAG.{picture_ext}``."""
    return _markdown(report, picture_ext, pictures_per_batch)[0]


def _markdown(report: dict[str, Any], picture_ext: str, pictures_per_batch: int | None) -> tuple[str, list[str]]:
    """:func:`report_markdown`'s text and the names (``HOUSE_TAG``, no extension) of the
    pictures it links, each once, in the order first linked."""
    linked: dict[str, None] = {}

    def picture(alt: str, name: str) -> str:
        linked[name] = None
        return f"![{alt}](pictures/{name}.{picture_ext})"

    lines = _header_lines(report, pictures_per_batch)
    if report.get("controls"):
        lines += _controls_markdown(report, picture)
    lines += _batch_lines(report, picture, pictures_per_batch)
    if report["redesigned"]:
        lines += _redesign_lines(report, picture)
    return "\n".join(lines) + "\n", list(linked)


def _header_lines(report: dict[str, Any], pictures_per_batch: int | None) -> list[str]:
    """The title, the criteria, the houses and views checked, and the redesigns adopted before."""
    cfg = report["config"]
    lines = [
        f"# Texture QC: {report['passed']} / {report['total']} houses pass",
        "",
        f"Criteria: registered >= {cfg['min_registered']:.0%} of "
        f"{cfg['azimuths'] * len(cfg['elevations_deg'])} views, camera error <= "
        f"{cfg['max_camera_error']} of the camera distance, SfM coverage >= "
        f"{cfg['min_coverage']:.0%} of GT points within {cfg['coverage_threshold_m']} m"
        + (f", texture repetition <= {cfg['max_repetition']:g}" if "max_repetition" in cfg else "")
        + (f"; SIFT first octave {cfg['first_octave']}, matching: {cfg['matching']}" if "matching" in cfg else "")
        + ".",
        "",
    ]
    if pictures_per_batch is not None:
        first = "the first sample" if pictures_per_batch == 1 else f"the first {pictures_per_batch} samples"
        lines[2:2] = [f"_Pictures: {first} of each batch and every redesigned house before and after; "
                      "the others stay in the run's `DIR/qc/pictures/`._", ""]
    if "generator_version" in report:
        lines += [f"Houses of generator {report['generator_version']}, dataset seed {report['seed']}.", ""]
    if "width" in cfg:
        lines += [f"Views: {cfg['azimuths']} azimuths at {', '.join(f'{e:g}' for e in cfg['elevations_deg'])} "
                  f"degrees, {cfg['width']}x{cfg['height']}, {cfg['distance_factor']:g} of the framing distance.", ""]
    redesigned = {set_key(d["batch"], d["set"]) for d in report["redesigned"]}
    adopted = sorted({k for r in report["houses"] if r["tries"] > 1
                      for k in [parse_house_id(r["house"]).set_key] if k not in redesigned})
    if adopted:
        lines += [f"Sets checked with a redesign adopted from an earlier run "
                  f"(`assets/modules/texture_redesigns.toml`; tries counts it): {', '.join(adopted)}.", ""]
    return lines


def _batch_lines(report: dict[str, Any], picture, pictures_per_batch: int | None) -> list[str]:
    """A table a batch, a row a house, and its sample pictures."""
    lines: list[str] = []
    by_batch: dict[int, list] = {}
    for r in report["houses"]:
        by_batch.setdefault(parse_house_id(r["house"]).batch, []).append(r)
    for b in sorted(by_batch):
        lines += [
            f"## Batch {b}",
            "",
            "| house | registered | points | reproj. px | camera err | SfM coverage | repetition | tries | result |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in by_batch[b]:
            lines.append(
                f"| {r['house']} | {r['registered']}/{r['views']} | {r['points']} | "
                f"{r['reprojection_error_px']:.2f} | {r['camera_error']:.3f} | {r['sfm_coverage']:.1%} | "
                f"{_repetition(r)} | {r['tries']} | {'pass' if r['passed'] else 'FAIL: ' + r['failure']} |"
            )
        lines.append("")
        shown = by_batch[b][::2] if pictures_per_batch is None else by_batch[b][:pictures_per_batch]
        for r in shown:
            tag = texture_tag(r["detail"], r["variant"], r.get("contrast", 0.0))
            lines.append(picture(r["house"], f"{r['house']}_{tag}"))
        lines.append("")
    return lines


def _redesign_lines(report: dict[str, Any], picture) -> list[str]:
    """The redesigned sets, and each one's houses before and after."""
    lines = ["## Redesigned sets", ""]
    for d in report["redesigned"]:
        lines.append(
            f"- batch {d['batch']} set {d['set']}: {len(d['history'])} redesign(s), final detail "
            f"{d['final']['detail']}, variant {d['final']['variant']}, contrast {d['final']['contrast']}; "
            "failures: " + "; ".join(f for h in d["history"] for f in h["failures"])
        )
    lines += ["", "Each redesigned set's houses as first generated (above) and as kept (below):", ""]
    for d in report["redesigned"]:
        first = d["history"][0] if d["history"] else d["final"]
        before = texture_tag(first["detail"], first["variant"], first.get("contrast", 0.0))
        after = texture_tag(d["final"]["detail"], d["final"]["variant"], d["final"]["contrast"])
        for r in report["houses"]:
            h = parse_house_id(r["house"])
            if (h.batch, h.set) == (d["batch"], d["set"]):
                lines += [picture(f"{r['house']} before", f"{r['house']}_{before}"),
                          picture(f"{r['house']} after", f"{r['house']}_{after}"), ""]
    return lines


def _repetition(r: dict[str, Any]) -> str:
    """A result's repetition figure, with the shift (m) it was found at; '-' for a result made
    before the QC measured it."""
    if "repetition" not in r:
        return "-"
    dy, dx = r.get("repetition_shift_m") or (0.0, 0.0)
    return f"{r['repetition']:.3f}" + (f" at ({dy:g}, {dx:g}) m" if (dy or dx) else "")


def _factor(x: float | None) -> str:
    return "n/a" if x is None else ("inf" if not np.isfinite(x) else f"{x:.2f}x")


def _controls_markdown(report: dict[str, Any], picture) -> list[str]:
    """The margins and, for each control house, its figures beside its controls'."""
    from houses3k.qc.config import QCConfig
    from houses3k.qc.criteria import slack

    cfg = QCConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in report["config"].items()})
    m = report["margins"]
    lines = ["## Controls and margins", "",
             f"Known-bad controls (`houses3k qc --controls`, `houses3k.qc.controls`): {m['controls_failed']} "
             f"of {m['controls']} fail; {m['houses_passed']} of {m['houses']} generated houses pass.", ""]
    if m["pass"]:
        p = m["pass"]
        lines.append(f"- **Pass margin {_factor(p['factor'])}**: the closest generated house, {p['house']}, passes "
                     f"its tightest criterion ({p['criterion']}) by that factor.")
    if m["fail"]:
        f = m["fail"]
        lines.append(f"- **Fail margin {_factor(f['factor'])}**: the control closest to passing, {f['control']} of "
                     f"{f['house']}, fails {f['criterion']} by that factor.")
    lines += [f"- **Resolving power {_factor(m['resolving_power'])}**: the smaller of the two. A texture would "
              "have to be that much better or worse than these to be judged the other way "
              "(below 1x: a control passed).", "",
              "| control | failed | fail factor of the one closest to passing |", "| --- | --- | --- |"]
    for name, c in m.get("by_control", {}).items():
        lines.append(f"| {name} | {c['failed']} / {c['total']} | {_factor(c['fail_factor'])} ({c['closest']}) |")
    lines += ["",
              "![margins](margins.png)", "",
              "| house | texture | registered | camera err | SfM coverage | repetition | wrong pairs (not a criterion) "
              "| slack | result |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    houses = {r["house"]: r for r in report["houses"]}
    by_house: dict[str, list] = {}
    for r in report["controls"]:
        by_house.setdefault(r["house"], []).append(r)
    for hid, rows in by_house.items():
        for r in ([houses[hid]] if hid in houses else []) + rows:
            lines.append(f"| {hid} | {r.get('control') or 'generated'} | {r['registered']}/{r['views']} | "
                         f"{r['camera_error']:.4f} | {r['sfm_coverage']:.1%} | {_repetition(r)} | "
                         f"{r.get('wrong_pair_share', 0.0):.1%} | "
                         f"{_factor(slack(r, cfg)[0])} | {'pass' if r['passed'] else 'fail'} |")
    lines.append("")
    first = next(iter(by_house.values()), [])
    for r in first:
        tag = texture_tag(r["detail"], r["variant"], r.get("contrast", 0.0))
        lines.append(picture(f"{r['house']} {r['control']}", f"{r['house']}_{tag}_{r['control']}"))
    return lines + [""]


def margins_plot(report: dict[str, Any], out: Path) -> None:
    """Each house's and control's slack (log scale) by criterion, the pass line at 1: where the
    generated houses and the controls fall, and how far apart."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from houses3k.qc.config import QCConfig
    from houses3k.qc.controls import CONTROLS
    from houses3k.qc.criteria import criterion_ratios

    cfg = QCConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in report["config"].items()})
    groups = [("generated", report["houses"])] + [
        (name, [r for r in report.get("controls", []) if r["control"] == name]) for name in CONTROLS]
    groups = [(n, rs) for n, rs in groups if rs]
    names = list(criterion_ratios(report["houses"][0], cfg))
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.6), sharey=True)
    axes = np.atleast_1d(axes)
    lo, hi = 1e-2, 1e2
    for ax, crit in zip(axes, names, strict=True):
        for i, (g, rs) in enumerate(groups):
            v = np.clip([criterion_ratios(r, cfg)[crit] for r in rs], lo, hi)
            jitter = np.random.default_rng(i).uniform(-0.25, 0.25, len(v))   # a fixed scatter: plots stay byte-stable
            ax.scatter(i + jitter, v, s=8, alpha=0.6, color="tab:green" if g == "generated" else "tab:red")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylim(lo, hi)
        ax.set_xticks(range(len(groups)), [g for g, _ in groups], rotation=60, ha="right", fontsize=7)
        ax.set_title(crit, fontsize=9)
    axes[0].set_ylabel("ratio to threshold (> 1 passes)")
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def publish_report(qc_dir: Path, dest: Path, pictures_per_batch: int = 1, quality: int = 90) -> list[str]:
    """Copy a QC run's report (``qc_dir``: a dataset's ``qc/``) to ``dest`` for a repository:
    ``report.json``, ``texture_redesigns.toml`` and a ``report.md`` that shows ``pictures_per_batch``
    pictures a batch and every redesigned house before and after, those pictures as JPEG under
    ``dest/pictures/`` (JPEGs no longer linked are removed; other files stay). Returns the
    pictures written. Every linked picture must exist before anything is written."""
    qc_dir, dest = Path(qc_dir), Path(dest)
    report_path = qc_dir / "report.json"
    if not report_path.exists():
        raise FileNotFoundError(f"{report_path}: no QC report (run `houses3k qc` first)")
    report = json.loads(report_path.read_text())
    md, names = _markdown(report, "jpg", pictures_per_batch)
    missing = [n for n in names if not (qc_dir / "pictures" / f"{n}.png").exists()]
    if missing:
        raise FileNotFoundError(f"{qc_dir / 'pictures'}: the report links pictures that are not there: "
                                + ", ".join(f"{n}.png" for n in missing))
    pictures = dest / "pictures"
    pictures.mkdir(parents=True, exist_ok=True)
    for n in names:
        with atomic_path(pictures / f"{n}.jpg") as tmp:
            Image.open(qc_dir / "pictures" / f"{n}.png").convert("RGB").save(tmp, format="JPEG", quality=quality)
    for old in pictures.glob("*.jpg"):
        if old.stem not in names:
            old.unlink()
    if (qc_dir / "margins.png").exists():
        with atomic_path(dest / "margins.png") as tmp:
            tmp.write_bytes((qc_dir / "margins.png").read_bytes())
    write_text(dest / "report.json", report_path.read_text())
    write_text(dest / "report.md", md)
    if (qc_dir / "texture_redesigns.toml").exists():
        write_text(dest / "texture_redesigns.toml", (qc_dir / "texture_redesigns.toml").read_text())
    return [f"{n}.jpg" for n in names]

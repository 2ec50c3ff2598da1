"""Texture quality control: can structure-from-motion reconstruct the house from its textures?

For each (batch, set), 2 representative houses (a deterministic choice) are rendered from 108
views on a circular path (36 azimuths x 3 elevations) over a plain background, with no textured
ground. A ground would let SfM register every image of an untextured house while covering 1%
of it. pycolmap then runs SIFT on the CPU, matches each view with its neighbours along the
circular path (the circle closed, see :func:`view_pairs`) and runs incremental mapping. A
house passes when enough images register, the SfM cameras land on the true ones after a
similarity alignment, and above all the aligned SfM points cover the house's ground-truth
surface. Thresholds are config fields; see the README for the measurements behind them.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from groundwork.atomic import write_text
from groundwork.executor import run_tasks
from groundwork.seeding import rng_for
from houses3k.builder import build_house
from houses3k.dataset import GenerateConfig, generate
from houses3k.export.house_files import dumps
from houses3k.mesh.groundtruth import ground_truth_points
from houses3k.model.ids import BATCHES, N_HOUSES, SETS, HouseId, parse_house_id
from houses3k.model.vocabulary import load_vocabulary
from houses3k.qc.config import THRESHOLDS, QCConfig, QCResult, texture_tag
from houses3k.qc.controls import CONTROLS, control_house
from houses3k.qc.criteria import criteria_failures, judged, margins
from houses3k.qc.repetition import house_repetition
from houses3k.qc.report import margins_plot, overlay_picture, redesigns_toml, report_markdown
from houses3k.qc.sfm import evaluate, run_sfm
from houses3k.qc.views import render_views
from houses3k.render.scene import Scene
from houses3k.texture.redesigns import texture_entry, texture_params
from houses3k.version import GENERATOR_VERSION


def check_house(house, gt_points: np.ndarray, cfg: QCConfig, keep_dir: Path | None = None,
                flat_grey: bool = False, control: str = "") -> tuple[QCResult, dict[str, Any]]:
    """Render, reconstruct and judge one house (in memory); ``control`` (a name of
    :data:`houses3k.qc.controls.CONTROLS`) judges that control of it instead, ``flat_grey``
    is the flat-grey one."""
    t0 = time.perf_counter()
    control = control or ("flat_grey" if flat_grey else "")
    subject = control_house(house, control) if control else house
    work = Path(tempfile.mkdtemp(prefix="houses3k-qc-"))
    try:
        img_dir = work / "images"
        names, poses, cam = render_views(subject, cfg, img_dir)
        t_render = time.perf_counter() - t0
        run = run_sfm(img_dir, names, cam, work, cfg)
        ev = evaluate(run, names, poses, gt_points, cfg)
        ev["phase_seconds"] = {"render": round(t_render, 3), **ev["phase_seconds"]}
        if keep_dir is not None:
            keep_dir.mkdir(parents=True, exist_ok=True)
            shutil.copy(img_dir / names[1], keep_dir / "sample_view.png")
            ev["sample_pose"], ev["camera"] = poses[1], cam
            # the true depth of the sample view, so the overlay shows only points the view sees
            ev["sample_depth"] = Scene.from_house(house, ground=False).render(
                poses[1], cam, outputs=("depth",), nthreads=1)["depth"][0]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    t_texture = time.perf_counter()
    ev.update(_repetition_figures(subject))
    ev["phase_seconds"]["texture"] = round(time.perf_counter() - t_texture, 3)
    reasons = criteria_failures(ev, cfg)
    res = QCResult(house=str(house.id), registered=ev["registered"], views=cfg.n_views, points=ev["points"],
                   reprojection_error_px=ev["reprojection_error_px"], camera_error=ev["camera_error"],
                   sfm_coverage=ev["sfm_coverage"], passed=not reasons, seconds=time.perf_counter() - t0,
                   detail=float(house.meta["texture"]["detail"]), variant=int(house.meta["texture"]["variant"]),
                   contrast=float(house.meta["texture"].get("contrast", 0.0)), failure="; ".join(reasons),
                   control=control, verified_pairs=ev["verified_pairs"], wrong_pair_share=ev["wrong_pair_share"],
                   rejected_match_share=ev["rejected_match_share"], phase_seconds=ev["phase_seconds"],
                   repetition=ev["repetition"], repetition_shift_m=ev["repetition_shift_m"])
    return res, ev


def _repetition_figures(subject) -> dict[str, Any]:
    """The texture's repetition figure (:func:`houses3k.qc.repetition.house_repetition`) as a
    result's fields."""
    rep = house_repetition(subject)
    return {"repetition": rep["repetition"], "repetition_shift_m": rep["shift_m"]}


def _house_and_truth(hid: str, seed: int, **texture: float):
    """A house built in memory (``texture``: detail, variant, contrast; none = the textures the
    dataset holds) and its ground-truth points, (N, 3) m."""
    house = build_house(hid, seed=seed, **texture)
    gt, _ = ground_truth_points(house.geometry, seed)
    return house, gt


def _check_task(hid: str, seed: int, cfg: QCConfig, control: str) -> dict[str, Any]:
    house, gt = _house_and_truth(hid, seed)
    res, _ = check_house(house, gt, cfg, control=control)
    return asdict(res)


def check_houses(house_ids: list[str], cfg: QCConfig | None = None, seed: int = 0, flat_grey: bool = False,
                 workers: int = 0, control: str = "") -> list[dict[str, Any]]:
    """The QC of the named houses, built in memory with the textures a generated dataset of
    ``seed`` holds (adopted redesigns included), without redesigning any: one
    :class:`~houses3k.qc.config.QCResult` dict a house, in the order given. ``control``: judge
    that control of each house instead (``flat_grey``: the flat-grey one). For probing QC
    settings on the houses that decide them."""
    cfg = cfg or QCConfig()
    control = control or ("flat_grey" if flat_grey else "")
    if control and control not in CONTROLS:
        raise ValueError(f"unknown QC control {control!r}; the controls are {', '.join(CONTROLS)}")
    ids = []
    for h in house_ids:   # a bad id fails before any work
        try:
            ids.append(str(parse_house_id(h)))
        except ValueError as exc:
            raise ValueError(f"house {h!r}: {exc}") from None
    got = {task[0]: res for task, res in run_tasks(_check_task, [(h, seed, cfg, control) for h in ids], workers)}
    return [got[h] for h in ids]


def representatives(batch: int, set_: str, seed: int = 0, k: int = 2) -> list[int]:
    """The ``k`` geometry numbers checked for a (batch, set): a deterministic draw."""
    return sorted((rng_for(seed, "qc", batch, set_).choice(50, size=k, replace=False) + 1).tolist())


def config_digest(cfg: QCConfig) -> str:
    """Short hash of the QC settings that shape a result's figures: cached results are only
    reused under the same ones (the thresholds are not among them: a cached result is judged
    again, :func:`_cached`)."""
    shaping = {k: v for k, v in asdict(cfg).items() if k not in THRESHOLDS}
    return hashlib.sha256(json.dumps(shaping, sort_keys=True).encode()).hexdigest()[:10]


def with_texture_figures(result: dict[str, Any], seed: int = 0) -> dict[str, Any]:
    """``result`` (a QCResult dict) with the figures of its texture, computed where it was made
    before the QC had them (the repetition figure): its house is built again, with the result's
    texture settings and control, which gives the texture it was judged on."""
    if "repetition" in result:
        return result
    house = build_house(result["house"], seed=seed, detail=result.get("detail", 1.0),
                        variant=result.get("variant", 0), contrast=result.get("contrast", 0.0))
    subject = control_house(house, result["control"]) if result.get("control") else house
    return {**result, **_repetition_figures(subject)}


def _cached(path: Path, cfg: QCConfig, seed: int) -> dict[str, Any]:
    """A cached result, judged under ``cfg``'s thresholds (one made before a texture figure was
    measured gets it, and the cache keeps it)."""
    raw = json.loads(path.read_text())
    full = with_texture_figures(raw, seed)
    if full is not raw:
        write_text(path, dumps(full))
    return judged(full, cfg)


def control_houses(batch: int, seed: int = 0) -> list[HouseId]:
    """The 2 QC houses of a batch that the controls are run on: the representatives of one set
    of the batch, drawn by ``seed``."""
    set_ = SETS[int(rng_for(seed, "qc-controls", batch).integers(len(SETS)))]
    return [HouseId(batch, set_, n) for n in representatives(batch, set_, seed)]


def _tag(hid: str, detail: float, variant: int, contrast: float, control: str) -> str:
    return f"{hid}_{texture_tag(detail, variant, contrast)}" + (f"_{control}" if control else "")


def _qc_task(hid: str, seed: int, detail: float, variant: int, contrast: float, cfg: QCConfig,
             pictures: str, control: str = "") -> dict[str, Any]:
    house, gt = _house_and_truth(hid, seed, detail=detail, variant=variant, contrast=contrast)
    tag = _tag(hid, detail, variant, contrast, control)
    keep = Path(pictures) / tag
    res, ev = check_house(house, gt, cfg, keep_dir=keep, control=control)
    overlay_picture(keep / "sample_view.png", ev["aligned_points"], ev["sample_pose"], ev["camera"],
                    Path(pictures) / f"{tag}.png", depth=ev["sample_depth"])
    shutil.rmtree(keep, ignore_errors=True)
    return asdict(res)


def _result_path(results_dir: Path, hid: str, detail: float, variant: int, contrast: float,
                 cfg: QCConfig, control: str = "") -> Path:
    """Where one house's result under one texture setting (and control), QC config and
    generator version is cached (another generator may build the same id otherwise)."""
    tag = _tag(hid, detail, variant, contrast, control)
    return results_dir / f"{tag}_{config_digest(cfg)}_g{GENERATOR_VERSION}.json"


@dataclass
class SetTextures:
    """The textures of one (batch, set) through the QC loop: the settings now, the tries so far
    and the history of the tries that failed (their settings and failures)."""

    batch: int
    set: str
    detail: float = 1.0
    variant: int = 0
    contrast: float = 0.0
    tries: int = 1
    history: list[dict[str, Any]] = field(default_factory=list)

    @property
    def key(self) -> tuple[int, str]:
        return self.batch, self.set

    def settings(self) -> dict[str, Any]:
        """detail, variant and contrast, as the overrides and the report write them."""
        return {"detail": self.detail, "variant": self.variant, "contrast": self.contrast}

    def redesign(self, results: list[dict[str, Any]]) -> None:
        """Record this try's failures and move to the next try's settings."""
        self.history.append({**self.settings(),
                             "failures": [f"{r['house']}: {r['failure']}" for r in results if not r["passed"]]})
        # more variation, re-seeded paints and noise, and heavier wear on tones lifted off
        # black: raising the detail alone leaves a dark membrane roof dark and flat
        self.detail = round(self.detail * 1.6, 3)
        self.variant += 1
        self.contrast = round(self.contrast + 1.0, 3)
        self.tries += 1


def _record(overrides: dict[str, dict[str, Any]], st: SetTextures) -> None:
    """Put a set's texture settings, tries and history in the dataset's overrides (all 50 houses)."""
    entry = {**st.settings(), "tries": st.tries, "history": st.history}
    for n in range(1, N_HOUSES + 1):
        overrides[str(HouseId(st.batch, st.set, n))] = dict(entry)


def _try_score(rs: list[dict[str, Any]]) -> tuple[int, float]:
    """Houses passed, then registered share plus SfM coverage: which texture did best."""
    return (sum(r["passed"] for r in rs),
            sum(min(1.0, r["registered"] / max(1, r["views"])) + r["sfm_coverage"] for r in rs))


def _best_try(st: SetTextures, last: list[dict[str, Any]], results_dir: Path, cfg: QCConfig,
              seed: int) -> tuple[dict[str, Any], list[dict[str, Any]]] | None:
    """The texture settings of a set's best try and their results, or None if it is the last
    try's (earlier tries' results are read back from the per-house cache)."""
    best_params = st.settings()
    best, best_score = None, _try_score(last)
    for h in st.history:
        params = {"detail": h["detail"], "variant": h["variant"], "contrast": h.get("contrast", 0.0)}
        rs = []
        for n in representatives(st.batch, st.set, seed):
            path = _result_path(results_dir, str(HouseId(st.batch, st.set, n)), params["detail"], params["variant"],
                                params["contrast"], cfg)
            if path.exists():
                rs.append(_cached(path, cfg, seed))
        if len(rs) == len(last) and _try_score(rs) > best_score:
            best, best_score, best_params = rs, _try_score(rs), params
    return None if best is None else (best_params, best)


def _dataset_textures(batches: list[int], sets: list[str], seed: int,
                      overrides: dict[str, dict[str, Any]]) -> dict[tuple[int, str], SetTextures]:
    """Each (batch, set)'s textures as the dataset holds them: a redesign an earlier run
    recorded, else an adopted one (assets/modules/texture_redesigns.toml), else the defaults."""
    vocab = load_vocabulary()
    state = {}
    for b in batches:
        for s in sets:
            hid = HouseId(b, s, 1)
            p = texture_params(hid, seed, vocab, overrides)
            entry = texture_entry(hid, seed, vocab, overrides)
            # a redesign recorded in the dataset keeps its history, so an interrupted run still
            # re-exports the sets it changed
            history = list(overrides.get(str(hid), {}).get("history", []))
            state[(b, s)] = SetTextures(b, s, p.detail, p.variant, p.contrast, int(entry.get("tries", 1)), history)
    return state


def _check_sets(pending: set[tuple[int, str]], state: dict[tuple[int, str], SetTextures], seed: int,
                cfg: QCConfig, qc_dir: Path, workers: int, executor: str, ray_address: str | None,
                bar) -> dict[tuple[int, str], list[dict[str, Any]]]:
    """QC the representatives of every pending set under its current textures (a cached result
    is read back, a new one cached); their results by set."""
    results_dir, pictures = qc_dir / "results", qc_dir / "pictures"
    tasks, got = [], []
    for key in sorted(pending):
        st = state[key]
        for n in representatives(st.batch, st.set, seed):
            hid = str(HouseId(st.batch, st.set, n))
            path = _result_path(results_dir, hid, st.detail, st.variant, st.contrast, cfg)
            if path.exists():
                got.append(_cached(path, cfg, seed))
            else:
                tasks.append((hid, seed, st.detail, st.variant, st.contrast, cfg, str(pictures)))
    cached = len(got)
    for task, res in run_tasks(_qc_task, tasks, workers, executor, ray_address):
        write_text(_result_path(results_dir, task[0], *task[2:5], cfg), dumps(res))
        got.append(res)
        bar.update()
    bar.update(cached)
    by_set: dict[tuple[int, str], list[dict]] = {}
    for r in got:
        h = parse_house_id(r["house"])
        by_set.setdefault((h.batch, h.set), []).append(r)
    return by_set


def _check_controls(state: dict[tuple[int, str], SetTextures], seed: int, cfg: QCConfig, qc_dir: Path,
                    workers: int, executor: str, ray_address: str | None, bar) -> list[dict[str, Any]]:
    """Every control of the control houses of the batches checked, under their set's textures
    as the loop left them (a cached result is read back, a new one cached)."""
    results_dir, pictures = qc_dir / "results", qc_dir / "pictures"
    tasks, got = [], []
    for b in sorted({b for b, _ in state}):
        for hid in control_houses(b, seed):
            st = state.get((hid.batch, hid.set))
            if st is None:   # its set is not among those checked
                continue
            for control in CONTROLS:
                path = _result_path(results_dir, str(hid), st.detail, st.variant, st.contrast, cfg, control)
                if path.exists():
                    got.append(_cached(path, cfg, seed))
                else:
                    tasks.append((str(hid), seed, st.detail, st.variant, st.contrast, cfg, str(pictures), control))
    bar.total += len(tasks) + len(got)
    bar.update(len(got))
    for task, res in run_tasks(_qc_task, tasks, workers, executor, ray_address):
        write_text(_result_path(results_dir, task[0], *task[2:5], cfg, task[7]), dumps(res))
        got.append(res)
        bar.update()
    order = {name: i for i, name in enumerate(CONTROLS)}
    return sorted(got, key=lambda r: (parse_house_id(r["house"]), order.get(r["control"], len(order))))


def _qc_report(cfg: QCConfig, seed: int, final: dict[str, dict[str, Any]],
               state: dict[tuple[int, str], SetTextures], changed: list[tuple[int, str]],
               controls: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    houses = [final[k] for k in sorted(final)]
    report = {"config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
              "seed": seed, "generator_version": GENERATOR_VERSION, "houses": houses,
              "redesigned": [{"batch": b, "set": s, "history": state[(b, s)].history,
                              "final": state[(b, s)].settings()} for b, s in changed],
              "passed": sum(r["passed"] for r in final.values()), "total": len(final)}
    if controls is not None:
        report["controls"] = controls
        report["margins"] = margins(houses, controls, cfg)
    return report


def run_qc(out: Path, cfg: QCConfig | None = None, seed: int = 0, batches: list[int] | None = None,
           sets: list[str] | None = None, max_tries: int = 2, workers: int = 0, progress: bool = True,
           reexport: bool = True, executor: str = "local", ray_address: str | None = None,
           controls: bool = False) -> dict[str, Any]:
    """QC every (batch, set) of the dataset in ``out``, redesign failing sets, write the report
    (``cfg`` default: :class:`QCConfig`'s defaults). ``controls``: also run the known-bad
    controls (:mod:`houses3k.qc.controls`) of 2 houses a batch (:func:`control_houses`), and
    report them and the margins (:func:`houses3k.qc.criteria.margins`)."""
    cfg = cfg or QCConfig()
    qc_dir = out / "qc"
    (qc_dir / "pictures").mkdir(parents=True, exist_ok=True)
    (qc_dir / "results").mkdir(parents=True, exist_ok=True)
    ov_path = out / "texture_overrides.json"
    overrides: dict[str, dict[str, Any]] = json.loads(ov_path.read_text()) if ov_path.exists() else {}
    state = _dataset_textures(batches or list(BATCHES), sets or list(SETS), seed, overrides)
    final: dict[str, dict[str, Any]] = {}
    pending = set(state)
    bar = tqdm(total=len(state) * 2, desc="houses3k qc", unit="house", disable=not progress)
    while pending:
        by_set = _check_sets(pending, state, seed, cfg, qc_dir, workers, executor, ray_address, bar)
        nxt = {key for key in sorted(pending)
               if _settle(state[key], by_set.get(key, []), final, overrides, ov_path, max_tries, qc_dir, cfg, seed)}
        bar.total += 2 * len(nxt)
        pending = nxt
    control_rows = (_check_controls(state, seed, cfg, qc_dir, workers, executor, ray_address, bar)
                    if controls else None)
    bar.close()
    changed = sorted(k for k, st in state.items() if st.history)
    if reexport and changed:
        for b, s in changed:   # the dataset on disk must hold the textures that passed
            generate(GenerateConfig(out=out, batches=str(b), sets=s, seed=seed, progress=progress, workers=workers,
                                    executor=executor, ray_address=ray_address or ""))
    report = _qc_report(cfg, seed, final, state, changed, control_rows)
    write_text(qc_dir / "report.json", dumps(report))
    if control_rows is not None:
        margins_plot(report, qc_dir / "margins.png")
    write_text(qc_dir / "report.md", report_markdown(report))
    write_text(qc_dir / "texture_redesigns.toml", redesigns_toml(state, final, seed))
    return report



def _settle(st, rs: list[dict[str, Any]], final: dict[str, dict[str, Any]], overrides: dict[str, dict[str, Any]],
            ov_path: Path, max_tries: int, qc_dir: Path, cfg: QCConfig, seed: int) -> bool:
    """A set's houses checked (``rs``) into ``final``; whether the set is redesigned and checked
    again. Out of tries, the texture that did best is kept, which is not always the last (a
    stronger redesign can register fewer views); every change of a set's texture is recorded in
    the overrides file at once."""
    for r in rs:
        r["tries"] = st.tries
        final[r["house"]] = r
    if all(r["passed"] for r in rs):
        return False
    if st.tries >= max_tries:
        best = _best_try(st, rs, qc_dir / "results", cfg, seed)
        if best is not None:
            params, best_rs = best
            st.detail, st.variant, st.contrast = params["detail"], params["variant"], params["contrast"]
            for r in best_rs:
                final[r["house"]] = {**r, "tries": st.tries}
            _record(overrides, st)
            write_text(ov_path, dumps(overrides))
        return False
    st.redesign(rs)
    _record(overrides, st)
    write_text(ov_path, dumps(overrides))
    return True

def _texture_figures_task(index: int, result: dict[str, Any], seed: int) -> dict[str, Any]:
    return with_texture_figures(result, seed)


def rejudge(report_dir: Path, cfg: QCConfig | None = None, workers: int = 0, progress: bool = True) -> dict[str, Any]:
    """Judge a QC report's results again under the current criteria, without running SfM again:
    the figures of each house and control stay as measured, the texture figures a result lacks
    are computed (its house built again), and the report in ``report_dir`` (``report.json``,
    ``report.md`` linking its pictures as JPEG, ``margins.png``) is written anew. ``cfg``: the
    thresholds to judge by (default: :class:`QCConfig`'s); the settings that shape the figures
    are the report's. A house that fails now is reported, not redesigned: run ``houses3k qc``."""
    report_dir = Path(report_dir)
    path = report_dir / "report.json"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no QC report to judge again")
    report = json.loads(path.read_text())
    if report.get("generator_version") != GENERATOR_VERSION:
        raise ValueError(f"{path}: a report on houses of generator {report.get('generator_version')}, not "
                         f"{GENERATOR_VERSION}: its houses cannot be built again as they were")
    thresholds = cfg or QCConfig()
    shaping = {k: tuple(v) if isinstance(v, list) else v for k, v in report["config"].items() if k not in THRESHOLDS}
    cfg = QCConfig(**shaping, **{k: getattr(thresholds, k) for k in THRESHOLDS})
    rows = report["houses"] + report.get("controls", [])
    seed = int(report["seed"])
    done = list(rows)
    todo = [(i, r, seed) for i, r in enumerate(rows) if "repetition" not in r]
    with tqdm(total=len(todo), desc="texture figures", unit="result", disable=not progress) as bar:
        for task, res in run_tasks(_texture_figures_task, todo, workers):
            done[task[0]] = res
            bar.update()
    judged_rows = [judged(r, cfg) for r in done]
    houses, controls = judged_rows[:len(report["houses"])], judged_rows[len(report["houses"]):]
    report.update({"config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
                   "houses": houses, "passed": sum(r["passed"] for r in houses), "total": len(houses)})
    if "controls" in report:
        report["controls"] = controls
        report["margins"] = margins(houses, controls, cfg)
        margins_plot(report, report_dir / "margins.png")
    write_text(path, dumps(report))
    write_text(report_dir / "report.md", report_markdown(report, "jpg", pictures_per_batch=1))
    return report

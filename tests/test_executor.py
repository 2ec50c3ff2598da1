"""The executor seam: local processes and Ray give identical outputs, and a worker killed
mid-task is retried."""
import json
import os
import signal
from pathlib import Path

import pytest

from groundwork.executor import run_tasks


def square_or_die_once(i: int, marker_dir: str) -> int:
    """Task 3 kills its own worker process the first time it runs."""
    marker = Path(marker_dir) / f"died-{i}"
    if i == 3 and not marker.exists():
        marker.write_text("x")
        os.kill(os.getpid(), signal.SIGKILL)
    return i * i


def failing(i: int) -> int:
    raise ValueError(f"bad input {i}")


def test_local_executor_retries_a_killed_worker(tmp_path):
    got = dict((t[0], r) for t, r in run_tasks(square_or_die_once, [(i, str(tmp_path)) for i in range(6)], workers=2))
    assert got == {i: i * i for i in range(6)}
    assert (tmp_path / "died-3").exists()


def test_task_errors_are_raised_not_retried():
    with pytest.raises(ValueError, match="bad input"):
        list(run_tasks(failing, [(1,), (2,)], workers=2))


def test_unknown_executor():
    with pytest.raises(ValueError, match="unknown executor 'spark'"):
        list(run_tasks(failing, [(1,)], executor="spark"))


def test_ray_missing_gives_a_clear_message(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(ImportError, match=r"pip install 'houses3k\[ray\]'"):
        list(run_tasks(failing, [(1,)], executor="ray"))


# ------------------------------------------------------------------------------------ Ray
@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    # the test module's task functions must import on Ray's workers
    here = str(Path(__file__).parent)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join([here, os.environ.get("PYTHONPATH", "")])}})
    yield ray
    ray.shutdown()


def test_ray_retries_a_killed_worker(ray_local, tmp_path):
    got = dict((t[0], r) for t, r in run_tasks(square_or_die_once, [(i, str(tmp_path)) for i in range(6)],
                                               executor="ray"))
    assert got == {i: i * i for i in range(6)}
    assert (tmp_path / "died-3").exists()


def test_ray_task_errors_are_raised(ray_local):
    with pytest.raises(ValueError, match="bad input"):
        list(run_tasks(failing, [(1,)], executor="ray"))


def test_ray_generation_is_identical_to_local(ray_local, tmp_path):
    from houses3k.dataset import GenerateConfig, generate

    kw = dict(batches="2", sets="A-B", houses="3-4", formats="obj", progress=False)
    local = generate(GenerateConfig(out=tmp_path / "local", workers=2, **kw))
    on_ray = generate(GenerateConfig(out=tmp_path / "ray", executor="ray", **kw))
    assert local["houses"] == on_ray["houses"] == 4
    assert on_ray["dataset_hash"] == local["dataset_hash"]
    assert (tmp_path / "local" / "manifest.json").read_bytes() == (tmp_path / "ray" / "manifest.json").read_bytes()


def test_ray_evaluation_scores_equal_local(ray_local):
    from benchmark.protocol import Protocol
    from benchmark.scoring.evaluate import evaluate_player

    houses = ["BAT1_SETA_HOUSE3", "BAT1_SETB_HOUSE5", "BAT2_SETC_HOUSE7"]
    cfg = Protocol().env_config("geometry", 1)
    local = evaluate_player("random", houses, cfg, workers=2, progress=False, chunk=1)
    on_ray = evaluate_player("random", houses, cfg, progress=False, chunk=1, executor="ray")
    assert json.dumps(local) == json.dumps(on_ray)


@pytest.mark.slow
def test_ray_qc_is_identical_to_local(ray_local, tmp_path):
    from houses3k.dataset import GenerateConfig, generate
    from houses3k.qc.campaign import representatives, run_qc
    from tests.houses3k.test_qc import SMALL as small  # smaller views: SfM registers some of these houses
    reports = {}
    nums = ",".join(map(str, representatives(3, "A")))
    for ex in ("local", "ray"):
        out = tmp_path / ex
        generate(GenerateConfig(out=out, batches="3", sets="A", houses=nums, formats="obj", progress=False))
        rep = run_qc(out, small, batches=[3], sets=["A"], max_tries=1, progress=False, reexport=False,
                     executor=ex, workers=2)
        # everything but the timings
        reports[ex] = [{k: v for k, v in h.items() if k not in ("seconds", "phase_seconds")} for h in rep["houses"]]
    assert len(reports["local"]) == 2 and all(h["registered"] > 0 for h in reports["local"])
    assert json.dumps(reports["local"]) == json.dumps(reports["ray"])   # NaN-safe equality


def test_ray_benchmark_run_is_identical_to_local(ray_local, tmp_path):
    from benchmark import runs
    from benchmark.protocol import Budget

    b = Budget("tiny", episodes=2, train_eval_houses=1, test_eval_houses=1, train_max_steps=6, torch_threads=1)
    docs = {}
    for ex in ("local", "ray"):
        runs.run("geometry", [2], b, out=tmp_path / ex, workers=2, progress=False, executor=ex)
        docs[ex] = json.loads((tmp_path / ex / "geometry" / "batch_02.json").read_text())
    for d in docs.values():
        d.pop("wall_s"), d.pop("train_wall_s")
        for part in d["results"].values():   # the policy file's name holds its run directory
            for e in part["episodes"]:
                e.pop("policy")
    assert docs["local"] == docs["ray"]


def _kill_one_worker_during(job, find_workers, timeout=120.0):
    """Run ``job`` in a thread; SIGKILL the first worker process ``find_workers`` reports once it
    shows up. Returns (job's result, pid killed)."""
    import threading
    import time

    out, killed = {}, []
    t = threading.Thread(target=lambda: out.setdefault("r", job()))
    t.start()
    deadline = time.time() + timeout
    while t.is_alive() and not killed and time.time() < deadline:
        for proc in find_workers():
            try:
                proc.kill()
                killed.append(proc.pid)
                break
            except Exception:
                continue
        time.sleep(0.02)
    t.join(timeout)
    return out.get("r"), killed


def _generation(out, **kw):
    from houses3k.dataset import GenerateConfig, generate

    return generate(GenerateConfig(out=out, batches="4", sets="A-C", houses="1-4", formats="obj", progress=False, **kw))


def test_generation_survives_a_killed_local_worker(tmp_path):
    import psutil

    reference = _generation(tmp_path / "ref", workers=1)
    me = psutil.Process()

    def pool_workers():
        return [c for c in me.children(recursive=True) if "multiprocessing" in " ".join(c.cmdline())
                and "resource_tracker" not in " ".join(c.cmdline())]

    got, killed = _kill_one_worker_during(lambda: _generation(tmp_path / "killed", workers=2), pool_workers)
    assert killed, "no worker was killed"
    assert got["dataset_hash"] == reference["dataset_hash"] and got["houses"] == 12


def test_generation_survives_a_killed_ray_worker(ray_local, tmp_path):
    import psutil

    reference = _generation(tmp_path / "ref", workers=1)

    def ray_workers():
        return [p for p in psutil.process_iter(["cmdline"])
                if "ray::build_and_write" in " ".join(p.info["cmdline"] or [])]

    got, killed = _kill_one_worker_during(lambda: _generation(tmp_path / "killed", executor="ray"), ray_workers)
    assert killed, "no Ray worker was seen running a task"
    assert got["dataset_hash"] == reference["dataset_hash"] and got["houses"] == 12

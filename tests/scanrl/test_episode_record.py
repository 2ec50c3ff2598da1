"""The env's episodes stay bit for bit what they were when the record was made: observations
(sha256 of each step's bytes), coverage and ends of two fixed episodes on BAT6_SETA_HOUSE44, and
their rewards to 1e-12.

The record (tests/scanrl/data/episode_record.json) was written before the package's modules moved into
subpackages, to show that the move changed no behaviour. Rewrite it only for a change meant to
alter episodes, and say so in the commit: ``python -m tests.scanrl.test_episode_record``.
"""
import hashlib
import json
from pathlib import Path

import numpy as np

RECORD = Path(__file__).parent / "data" / "episode_record.json"


def record() -> dict:
    import scanrl  # noqa: F401  (registers the gym ids)
    from scanrl.env import ScanEnv

    out = {}
    for name, space, steps in (("discrete", "discrete", 30), ("continuous", "continuous", 10)):
        env = ScanEnv(house="BAT6_SETA_HOUSE44", action_space=space)
        obs, info = env.reset(seed=0)
        rng = np.random.default_rng(7)
        rows = [{"obs": hashlib.sha256(obs.tobytes()).hexdigest(), "coverage": info["coverage"]}]
        for _ in range(steps):
            action = int(rng.integers(6)) if space == "discrete" else rng.uniform(-1, 1, 3).astype(np.float32) * \
                env.action_space.high
            obs, reward, terminated, truncated, info = env.step(action)
            rows.append({"obs": hashlib.sha256(obs.tobytes()).hexdigest(), "reward": float(reward),
                         "coverage": float(info["coverage"]), "end": bool(terminated or truncated)})
            if terminated or truncated:
                break
        out[name] = rows
    return out


def test_the_fixed_episodes_are_unchanged_bit_for_bit():
    want = json.loads(RECORD.read_text())
    got = json.loads(json.dumps(record()))
    for name in want:
        assert len(got[name]) == len(want[name]), name
        for k, (g, w) in enumerate(zip(got[name], want[name], strict=False)):
            # rewards to 1e-12: their movement term is a distance between poses made with sin
            # and cos, whose last bit numpy rounds by the CPU's SIMD path (an AMD host differed
            # from the Intel one that made the record by 4e-16); everything else bit for bit
            assert {**g, "reward": None} == {**w, "reward": None}, f"{name} episode, step {k}: {g} != {w}"
            if "reward" in w:
                assert abs(g["reward"] - w["reward"]) <= 1e-12, f"{name} episode, step {k}: {g} != {w}"


if __name__ == "__main__":
    RECORD.write_text(json.dumps(record(), indent=1) + "\n")
    print(f"wrote {RECORD}")

"""The episode limits have one home (scanrl.limits): the env is registered with them, so that
Gymnasium's TimeLimit owns truncation under gymnasium.make, the protocol reads them, and no code
path spells a step count as a literal."""
import re
from pathlib import Path

import gymnasium as gym
import pytest

from benchmark.protocol import BUDGETS, Protocol
from scanrl.config import EnvConfig
from scanrl.env import ScanEnv
from scanrl.limits import CURVE_STEPS, EVAL_STEPS, TRAIN_STEPS

ROOT = Path(__file__).resolve().parents[1]
HOUSE = "BAT1_SETA_HOUSE3"
#: a step count given as a literal where a limit is meant
LITERAL = re.compile(r"\b(max_steps|eval_steps|gennbv_steps|train_max_steps|horizon|max_episode_steps)\s*[=:]\s*"
                     r"(int\s*(\|\s*None\s*)?=\s*)?\d+\b")


def test_the_registered_envs_carry_the_training_limit_and_the_protocol_reads_the_rest():
    for env_id in ("ScanRL-v0", "ScanRLContinuous-v0"):
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == TRAIN_STEPS == EnvConfig().max_steps
        assert spec.kwargs["truncate"] is False
    p = Protocol()
    assert (p.eval_steps, p.horizon, p.gennbv_steps) == (EVAL_STEPS, CURVE_STEPS, CURVE_STEPS)
    assert BUDGETS["paper"].train_max_steps == TRAIN_STEPS


def test_under_gymnasium_make_the_time_limit_truncates_and_a_direct_env_itself():
    env = gym.make("ScanRL-v0", house=HOUSE, target_store=None, max_episode_steps=3)
    assert env.unwrapped.truncate is False
    env.reset(seed=0)
    got = [env.step(0)[2:4] for _ in range(3)]
    assert got == [(False, False), (False, False), (False, True)]   # truncated by the wrapper, at 3
    direct = ScanEnv(house=HOUSE, target_store=None, max_steps=2)
    direct.reset(seed=0)
    assert [direct.step(0)[3] for _ in range(2)] == [False, True]


def test_no_code_path_spells_a_step_limit_as_a_literal():
    found = [f"{f.relative_to(ROOT)}:{i}: {line.strip()}"
             for pkg in ("groundwork", "houses3k", "scanrl", "benchmark") for f in sorted((ROOT / pkg).rglob("*.py"))
             if f.name != "limits.py"
             for i, line in enumerate(f.read_text().splitlines(), 1) if LITERAL.search(line.split("#")[0])]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("line", ["max_steps=50", "horizon: int = 30", "eval_steps: int | None = 50"])
def test_the_literal_check_sees_one(line):
    assert LITERAL.search(line)

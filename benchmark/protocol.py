"""The benchmark's fixed task: environment, terminal coverages, step limits, evaluation seeds
and training budgets. Change any of these and the scores are no longer comparable, which is why
every score records the versions it was made with.

Protocol 2 scores every episode against its house's ceiling (:mod:`benchmark.scoring.ceilings`)
and ranks the paper's tracks by view efficiency, the gennbv track by normalized AUC@30, each with
intervals over geometries (:mod:`benchmark.scoring.against_ceilings`). Protocol 3 is protocol 2
with the fewest steps of a house taken from the exact search (proven, where protocol 2's came from
a beam search that policies could beat); the AUC's ceiling and every env are as before, so only
view efficiency and beats-the-ceiling change. Its env is protocol 1's."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from groundwork.options import option
from houses3k.release import version_details as dataset_version_details
from scanrl.agents import registry
from scanrl.config import EnvConfig
from scanrl.limits import CURVE_STEPS, EVAL_STEPS, TRAIN_STEPS

__all__ = ["PROTOCOL_VERSION", "Protocol", "Budget", "BUDGETS", "budget", "version_details"]

#: Part of every score: bump it whenever a change alters how a policy is scored, so that scores of
#: different protocols are never ranked together.
PROTOCOL_VERSION = "3"


def version_details() -> str:
    """What ``benchmark --version`` names beside the package: the generator, the released
    dataset and the protocol."""
    return f"{dataset_version_details()}, benchmark protocol {PROTOCOL_VERSION}"


@dataclass(frozen=True)
class Protocol:
    """Evaluation settings of the multi-house benchmark (the paper's) and of GenNBV's."""

    terminal_default: float = option(0.96, "terminal coverage (fraction)")
    terminal_low: float = option(0.87, "terminal coverage of the hardest batches")
    low_batches_random: tuple[int, ...] = option((8, 10), "batches at terminal_low on the random split")
    low_batches_geometry: tuple[int, ...] = option((7, 8, 10), "batches at terminal_low on the geometry split")
    eval_steps: int = option(EVAL_STEPS, "step limit of an evaluation episode (solved = terminal within it)")
    horizon: int = option(CURVE_STEPS, "steps of the AUC and final-coverage scores")
    gennbv_steps: int = option(CURVE_STEPS, "GenNBV protocol: steps per episode, no early stop")
    eval_seed: int = option(0, "first evaluation seed (episode i uses eval_seed + i)")

    def low_batches(self, split: str) -> tuple[int, ...]:
        """The batches of ``split`` whose terminal coverage is ``terminal_low``."""
        return self.low_batches_geometry if split == "geometry" else self.low_batches_random

    def terminal(self, split: str, batch: int) -> float:
        return self.terminal_low if batch in self.low_batches(split) else self.terminal_default

    def env_config(self, split: str, batch: int, action_space: str = "discrete") -> EnvConfig:
        """The multi-house environment: elevations 10/45/80, distances 100/125/150, 45 deg."""
        if split == "gennbv":
            # no early stop: coverage never exceeds 1
            return EnvConfig(action_space=action_space, terminal_coverage=1.0, max_steps=self.gennbv_steps)
        return EnvConfig(action_space=action_space, terminal_coverage=self.terminal(split, batch),
                         max_steps=self.eval_steps)

    def generalist_env_config(self, split: str, action_space: str = "discrete") -> EnvConfig:
        """:meth:`env_config` for houses of every batch at once: each house ends at its own
        batch's terminal coverage."""
        return EnvConfig(action_space=action_space, terminal_coverage=self.terminal_default,
                         terminal_coverage_by_batch=tuple((b, self.terminal_low) for b in self.low_batches(split)),
                         max_steps=self.eval_steps)


@dataclass(frozen=True)
class Budget:
    """How much a ``benchmark run`` trains and evaluates per batch."""

    name: str
    episodes: int = field(metadata={"help": "training episodes per batch and split"})
    train_eval_houses: int = field(metadata={"help": "train houses evaluated (0 = all 225)"})
    test_eval_houses: int = option(0, "test houses evaluated (0 = all 25)")
    batch_size: int = option(32, "DQN minibatch (benchmark study's winner, with scanrl train's collection defaults; "
                             "the paper's multi-house minibatch was 10)")
    train_max_steps: int = option(TRAIN_STEPS, "training episode step limit")
    algo: str = option("dqn", "training algorithm: dqn (benchmark study's winner) or ppo (GenNBV's)")
    prepare: bool = option(True, "build the batch's houses into the target store first (off: each is built when "
                           "first drawn)")
    torch_threads: int = option(0, "training threads (0: all cores locally, 1 in a Ray task); equal counts give "
                                "bit-identical policies")

    def run_name(self, prefix: str) -> str:
        """A training run's name: ``prefix``, the budget and (if not DQN) the algorithm."""
        return f"{prefix}_{self.name}" + ("" if self.algo == "dqn" else f"_{self.algo}")


BUDGETS = {
    "paper": Budget("paper", episodes=2500, train_eval_houses=0),
    # a smoke-sized run: the whole 12-batch x 2-split table in well under an hour on 2 cores
    "small": Budget("small", episodes=20, train_eval_houses=10, train_max_steps=EVAL_STEPS),
}


def budget(name: str, **overrides) -> Budget:
    if name not in BUDGETS:
        raise ValueError(f"unknown budget {name!r} (known: {', '.join(BUDGETS)})")
    b = replace(BUDGETS[name], **overrides)
    known = registry.names("discrete")   # the benchmark's env takes discrete actions
    if b.algo not in known:
        raise ValueError(f"unknown training algorithm {b.algo!r} for a benchmark run (known: {', '.join(known)})")
    return b

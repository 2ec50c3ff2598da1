"""The fewest steps from the start pose that reach the goal, proven: an exhaustive search over
(pose, poses seen) with admissible bounds, every sequence it accepts replayed in the env.

The coverage model is the union of the views' masks (:mod:`scanrl.bounds.views`). The env fuses
the views into one TSDF instead, which can cover a little more or less than the union, so the
search and the env are reconciled in both directions:

- upward (a sequence the search accepts): it is replayed in the env and taken only if the
  replay passes the goal, so an accepted sequence always reaches it on replay;
- downward (the proof that nothing shorter reaches the goal): lengths are searched with the goal
  lowered by ``margin``, so a sequence whose replay beats its union by up to ``margin`` is not
  missed. Every replay's excess (replayed minus union) is recorded; the proof holds when the
  largest excess seen stays under the margin (``margin_held``), and the ceilings report the excess
  per track.

Search: iterative deepening on the length ``k`` from the path-free bound (:mod:`scanrl.bounds.cover`)
up to one short of the incumbent (the beam search's replayed sequence), depth first in numba. A
node at depth ``d`` is cut when its union plus the ``k - d`` largest gains of the poses within
``k - d`` moves cannot reach the lowered goal (each view adds at most its gain against the union
so far: coverage is submodular), or when its (pose, poses seen) was met before at no greater depth.
A house whose search passes ``node_limit`` nodes is left with its proven lower bound and the
incumbent as its upper one.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numba import njit, types
from numba.typed import Dict

from scanrl.bounds.beam import fewest_steps, replay
from scanrl.bounds.cover import fewest_views
from scanrl.bounds.views import PoseGraph, view_masks
from scanrl.bounds.words import pack, top_gains
from scanrl.bounds.words import popcount as _popcount

#: Bumped when a change to the search, or to the reachable surface a ceiling record holds beside
#: it, can change what a record says: cached records of another version are made again.
SEARCH_VERSION = 3
#: The lowered goal's margin (a share of the ground-truth points): how much more a fused
#: sequence may cover than its union without the proof missing it.
DEFAULT_MARGIN = 0.01
#: The widest margin a search is made again with, where a fusion beat its union by more than the
#: one it had.
MAX_MARGIN = 0.05
#: Nodes one house's search may visit before it is left bounded, not proven.
DEFAULT_NODE_LIMIT = 20_000_000
#: Sequences of one length (distinct sets of poses) fused, best union first, before the length
#: is given up on.
REPLAYS_PER_LENGTH = 512
_CANDIDATES = 4096


@dataclass
class ExactBound:
    """``lower``: no sequence of fewer steps reaches the goal (under the margin); ``upper``: the
    steps of ``actions``, a sequence whose replay reaches it (None: none found within the step
    limit); ``proven`` when they meet and the margin held. ``path_free_views``: the fewest poses
    covering the goal if the camera could jump (start included); ``max_excess``: the largest
    replayed-minus-union coverage of the replays made."""

    goal: float
    lower: int | None
    upper: int | None
    actions: list[int]
    replayed_coverage: float | None
    union_coverage: float | None
    path_free_views: int | None
    margin: float
    max_excess: float
    margin_held: bool
    replays: int
    nodes: int
    search_complete: bool
    excesses: list[float] = field(default_factory=list, repr=False)

    @property
    def proven(self) -> bool:
        """The fewest steps settled: ``lower == upper`` (both None: no sequence of any length
        reaches the goal, since every view together falls short)."""
        return self.search_complete and self.margin_held and self.lower == self.upper

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("excesses")
        return {**d, "proven": self.proven}


def count_needed(goal: float, n_points: int) -> int:
    """The fewest covered points whose share ``c / n_points`` (as the env computes it) exceeds
    ``goal``: the env ends an episode when coverage > goal."""
    c = max(0, int(np.floor(goal * n_points)))
    while c <= n_points and c / n_points <= goal:
        c += 1
    while c > 0 and (c - 1) / n_points > goal:
        c -= 1
    return c


def exact_fewest(env, goal: float | None = None, max_steps: int | None = None, beam: int = 300,
                 margin: float = DEFAULT_MARGIN, node_limit: int = DEFAULT_NODE_LIMIT) -> ExactBound:
    """The proven fewest steps of ``env`` (discrete action space, a reset env or not) to
    ``goal`` (default: the env's terminal coverage for its target) within ``max_steps`` (default:
    the env's limit); see the module doc. Where a fusion beats its union by more than the margin
    (the proof would not hold), the search is made again with twice that excess as its margin, up
    to :data:`MAX_MARGIN`. The env is left reset."""
    b = _exact_fewest(env, goal, max_steps, beam, margin, node_limit)
    while not b.margin_held and b.margin < MAX_MARGIN:
        b = _exact_fewest(env, goal, max_steps, beam, min(MAX_MARGIN, 2.0 * b.max_excess), node_limit)
    return b


def _exact_fewest(env, goal: float | None, max_steps: int | None, beam: int, margin: float,
                  node_limit: int) -> ExactBound:
    cfg = env.cfg
    if cfg.action_space != "discrete":
        raise ValueError("exact_fewest needs the discrete action space")
    env.reset(seed=0)
    goal = env.terminal_coverage if goal is None else float(goal)
    max_steps = cfg.max_steps if max_steps is None else int(max_steps)
    graph = PoseGraph(cfg)
    seen = view_masks(env)
    masks = np.stack([seen(p) for p in graph.poses])
    n_points = masks.shape[1]
    need = count_needed(goal, n_points)
    low_need = max(0, need - int(np.ceil(margin * n_points)))
    views, cover_proven = fewest_views(masks, low_need, graph.start)
    state = _Search(env, seen, masks, graph, goal, need, low_need)
    inc = fewest_steps(env, goal=goal, max_steps=max_steps, beam=beam, seen=seen)
    if inc.steps is not None:
        state.note(inc.union_coverage, inc.replayed_coverage)
    upper = inc.steps if inc.steps is not None and inc.replayed_coverage > goal else None
    best = (list(inc.actions), inc.replayed_coverage, inc.union_coverage) if upper is not None else ([], None, None)
    lower = None if views is None else max(1, views - 1)
    complete = cover_proven
    k, settled = lower, False
    while views is not None and complete and k <= max_steps and (upper is None or k < upper):
        found = state.length(k, node_limit)
        if found is None:            # the node limit: k itself is not settled
            complete = False
            break
        if isinstance(found, str):   # "none": nothing of k steps comes within the margin
            settled = settled or found == "unreplayed"
            k += 1
            lower = lower if settled else k
            continue
        upper, best = k, found       # a sequence of k steps that the replay bears out
    if upper is not None and lower is not None:
        lower = min(lower, upper)
    env.reset(seed=0)
    max_excess = max(state.excesses) if state.excesses else 0.0
    return ExactBound(goal=goal, lower=lower, upper=upper, actions=[int(a) for a in best[0]],
                      replayed_coverage=best[1], union_coverage=best[2], path_free_views=views, margin=margin,
                      max_excess=max_excess, margin_held=max_excess <= margin, replays=len(state.excesses),
                      nodes=state.nodes, search_complete=complete, excesses=state.excesses)


class _Search:
    """One house's masks packed to bit words, and the replays made so far."""

    def __init__(self, env, seen, masks: np.ndarray, graph: PoseGraph, goal: float, need: int, low_need: int):
        self.env, self.seen, self.graph, self.goal, self.need, self.low_need = env, seen, graph, goal, need, low_need
        self.n_points = masks.shape[1]
        if len(graph.poses) > 192:
            raise ValueError(f"the exact search takes at most 192 poses, the env has {len(graph.poses)}")
        self.words = pack(masks)
        self.excesses: list[float] = []
        self.nodes = 0

    def _visits(self, actions: list[int]) -> list[int]:
        """The pose indices a sequence visits, the start's first."""
        out = [self.graph.start]
        for a in actions:
            out.append(int(self.graph.next[out[-1], a]))
        return out

    def note(self, union: float, replayed: float) -> None:
        self.excesses.append(float(replayed) - float(union))

    def length(self, k: int, node_limit: int):
        """Sequences of ``k`` steps: None at the node limit; the first (actions, replayed, union)
        whose replay passes the goal; ``"none"`` if no sequence does: none comes within the
        margin, or every one that does was fused and fell short; ``"unreplayed"`` if some within
        it were left unfused (more than the caps) and none of the rest passes."""
        acts = np.zeros((_CANDIDATES, k), dtype=np.int8)
        counts = np.zeros(_CANDIDATES, dtype=np.int64)
        out = np.zeros(2, dtype=np.int64)
        _search(self.words, self.graph.next, self.graph.hops, self.graph.start, self.low_need, k,
                max(0, node_limit - self.nodes), acts, counts, out)
        self.nodes += int(out[0])
        if out[1] < 0:
            return None
        got = int(min(out[1], _CANDIDATES))
        if got == 0:
            return "none"
        tried: set[frozenset] = set()
        for i in np.argsort(-counts[:got], kind="stable"):
            seq = acts[i].tolist()
            visits = self._visits(seq)
            if frozenset(visits) in tried:
                continue
            tried.add(frozenset(visits))
            union = float(counts[i]) / self.n_points
            fused = self.seen.fused_coverage([self.graph.poses[j] for j in visits])
            self.note(union, fused)
            if fused > self.goal:
                replayed = replay(self.env, seq)   # the env itself, for the record
                if replayed > self.goal:
                    return seq, replayed, union
            if len(tried) >= REPLAYS_PER_LENGTH:
                return "unreplayed"
        # every sequence within the margin fused, and none passes: k steps cannot reach the goal
        return "none" if out[1] <= _CANDIDATES else "unreplayed"


_KEY = types.UniTuple(types.int64, 4)


@njit(cache=True)
def _search(words, nxt, hops, start, need, k, node_limit, acts, counts, out):
    """Every sequence of ``k`` actions from ``start`` whose union holds >= ``need`` points, cut
    as the module doc says: the first ``len(acts)`` written to ``acts``/``counts``; ``out`` gets
    (nodes visited, sequences found, or -1 at the node limit)."""
    n, w = words.shape
    union = np.zeros((k + 1, w), dtype=np.uint64)
    union[0] = words[start]
    seen = np.zeros((k + 1, 3), dtype=np.int64)
    seen[0, start // 64] |= np.int64(1) << np.int64(start % 64)
    pose = np.zeros(k + 1, dtype=np.int64)
    pose[0] = start
    act = np.zeros(k + 1, dtype=np.int64)
    gains = np.zeros(n, dtype=np.int64)
    eligible = np.zeros(n, dtype=np.bool_)
    cur = np.zeros(3, dtype=np.int64)
    table = Dict.empty(key_type=_KEY, value_type=types.int64)
    depth, nodes, found = 0, 0, 0
    while depth >= 0:
        a = act[depth]
        if a >= 6:
            depth -= 1
            continue
        act[depth] = a + 1
        q = nxt[pose[depth], a]
        if q < 0:
            continue
        d = depth + 1
        c = 0
        for i in range(w):
            union[d, i] = union[depth, i] | words[q, i]
            c += _popcount(union[d, i])
        nodes += 1
        if nodes > node_limit:
            out[0], out[1] = nodes, -1
            return
        if d == k:
            if c >= need:
                if found < acts.shape[0]:
                    for i in range(k):
                        acts[found, i] = act[i] - 1
                    counts[found] = c
                found += 1
            continue
        cur[:] = seen[depth]
        cur[q // 64] |= np.int64(1) << np.int64(q % 64)
        key = (q, cur[0], cur[1], cur[2])
        if key in table and table[key] <= d:
            continue
        table[key] = d
        for j in range(n):
            eligible[j] = hops[q, j] <= k - d
        if c + top_gains(words, union[d], eligible, k - d, gains) < need:
            continue
        pose[d] = q
        seen[d] = cur
        act[d] = 0
        depth = d
    out[0], out[1] = nodes, found

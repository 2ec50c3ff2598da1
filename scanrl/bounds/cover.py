"""The path-free bound: the fewest poses of the env's pose set whose views cover the goal, if the
camera could jump between them: a depth-first branch and bound on bit words (:func:`fewest_views`),
and the same as an integer program on HiGHS through scipy's ``milp`` (:func:`fewest_views_milp`,
the reference the tests hold it to; HiGHS takes seconds where the search takes milliseconds).

No planner on that pose set, continuous ones included, needs fewer views: it is a lower bound on
the views of any sequence, and that bound minus one (the start view is free) on its steps. The
start pose is part of every sequence, so it is part of the cover.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from scanrl.bounds.words import pack, top_gains
from scanrl.bounds.words import popcount as _popcount


def fewest_views(masks: np.ndarray, need: int, start: int) -> tuple[int | None, bool]:
    """(the fewest poses, start included, whose masks' union (``masks`` (n_poses, P) bool) holds
    at least ``need`` points, True); None if every pose together holds fewer. Sizes are tried
    upwards; a size-``k`` search adds poses in increasing index and cuts a branch whose union plus
    the largest gains of the poses left cannot reach ``need``."""
    masks = np.asarray(masks, dtype=bool)
    if int(masks.any(axis=0).sum()) < need:
        return None, True
    words = pack(masks)
    for k in range(1, masks.shape[0] + 1):
        if _cover_exists(words, int(start), int(need), k):
            return k, True
    return None, True


def fewest_views_milp(masks: np.ndarray, need: int, start: int,
                      time_limit_s: float = 60.0) -> tuple[int | None, bool]:
    """(the fewest poses, start included, whose masks' union holds at least ``need`` points;
    whether HiGHS proved it). ``masks`` (n_poses, P) bool. None if even every pose together holds
    fewer; where HiGHS stops at ``time_limit_s``, its proven lower bound (rounded up) and False."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import csr_matrix, hstack, vstack

    masks = np.asarray(masks, dtype=bool)
    n = masks.shape[0]
    if int(masks.any(axis=0).sum()) < need:
        return None, True
    if int(masks[start].sum()) >= need:
        return 1, True
    # points seen by the same poses are one column, weighted by how many they are
    sig, weight = np.unique(np.packbits(masks, axis=0).T, axis=0, return_counts=True)
    seen_by = np.unpackbits(sig, axis=1, count=n).T.astype(bool)      # (n, G)
    keep = seen_by.any(axis=0)
    seen_by, weight = seen_by[:, keep], weight[keep].astype(np.float64)
    g = seen_by.shape[1]
    # variables: x (n) poses taken, y (g) groups held; y_g <= sum of the x that see it
    cover = hstack([-csr_matrix(seen_by.T.astype(np.float64)), csr_matrix(np.eye(g))])
    need_row = csr_matrix(np.concatenate([np.zeros(n), weight])[None, :])
    a = vstack([cover, need_row]).tocsr()
    lo = np.concatenate([np.full(g, -np.inf), [float(need)]])
    hi = np.concatenate([np.zeros(g), [np.inf]])
    lb = np.zeros(n + g)
    lb[start] = 1.0
    res = milp(np.concatenate([np.ones(n), np.zeros(g)]), constraints=LinearConstraint(a, lo, hi),
               integrality=np.ones(n + g), bounds=Bounds(lb, np.ones(n + g)),
               options={"time_limit": float(time_limit_s), "disp": False})
    if res.status == 0:
        return int(round(res.fun)), True
    bound = getattr(res, "mip_dual_bound", None)
    return (int(np.ceil(bound - 1e-6)) if bound is not None and np.isfinite(bound) else 1), False


@njit(cache=True)
def _cover_exists(words, start, need, k):
    """Whether ``k`` poses, ``start`` among them, hold >= ``need`` points together."""
    n, w = words.shape
    union = np.zeros((k + 1, w), dtype=np.uint64)
    union[1] = words[start]
    nxt = np.zeros(k + 1, dtype=np.int64)     # the next pose index to try at each depth
    gains = np.zeros(n, dtype=np.int64)
    eligible = np.zeros(n, dtype=np.bool_)
    depth = 1
    if _count(union[1]) >= need:
        return True
    nxt[1] = 0
    while depth >= 1:
        j = nxt[depth]
        if depth == k or j >= n:
            depth -= 1
            continue
        nxt[depth] = j + 1
        if j == start:
            continue
        c = 0
        for i in range(w):
            union[depth + 1, i] = union[depth, i] | words[j, i]
            c += _popcount(union[depth + 1, i])
        if c >= need:
            return True
        left = k - depth - 1
        if left == 0:
            continue
        # the poses after j: their gains against the union so far bound what ``left`` more add
        eligible[:] = False
        eligible[j + 1:] = True
        eligible[start] = False
        total = top_gains(words, union[depth + 1], eligible, left, gains)
        if c + total < need:
            continue
        depth += 1
        nxt[depth] = j + 1
    return False


@njit(cache=True)
def _count(row):
    c = 0
    for i in range(row.shape[0]):
        c += _popcount(row[i])
    return c

"""Result documents as the leaderboard's worker writes them, made from synthetic episodes: for
tests of the ranking and the page that need protocol-2 rows without scoring a policy."""
import numpy as np

from benchmark.scoring.against_ceilings import geometry_intervals, with_ceilings

HOUSES = [f"BAT{b}_SET{s}_HOUSE{g}" for b in (1, 2, 3) for g in range(1, 9) for s in "AB"]
CEILING = {"goal": 0.96, "fewest": 8, "auc_30": 0.9, "random_auc_30": 0.5}


def episodes(steps_of, solved=True, houses=HOUSES):
    """One episode a house: solved in ``steps_of(house)`` steps, its curve rising to 0.97."""
    out = []
    for h in houses:
        n = steps_of(h)
        curve = list(np.linspace(0.3, 0.97, n + 1))
        auc = float(np.mean((curve[1:] + [curve[-1]] * 30)[:30]))
        out.append({"house": h, "solved": solved, "steps": n, "auc_30": auc,
                    "coverage": " ".join(f"{c:.4f}" for c in curve)})
    return out


def result_doc(eps, track="geometry", ceiling=CEILING):
    """The worker's result document for episodes ``eps`` (every house at ``ceiling``)."""
    scored = with_ceilings(eps, {e["house"]: ceiling for e in eps})
    stats = geometry_intervals(scored, track, reps=300)
    summary = {"episodes": len(scored), "solved_ratio": float(np.mean([e["solved"] for e in scored])),
               "mean_steps": float(np.mean([e["steps"] for e in scored])), "mean_distance": 0.0,
               "auc_30": float(np.mean([e["auc_30"] for e in scored])), "final_coverage_30": 0.97,
               "chamfer": 1.0, "chamfer_m": 0.01,
               **{m: stats["metrics"][m]["mean"]["value"] for m in stats["metrics"]}}
    curve = [0.3] + list(np.mean([np.interp(np.arange(1, 31), np.arange(len(c)), c)
                                  for c in ([float(x) for x in e["coverage"].split()] for e in eps)], axis=0))
    return {"summary": summary, "stats": stats, "curve": [float(x) for x in curve], "eval_wall_s": 1.0}

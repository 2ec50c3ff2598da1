"""How few steps a discrete policy needs: the beam search (:mod:`scanrl.bounds.beam`), the exact
search that proves or bounds it (:mod:`scanrl.bounds.exact`), the path-free set-cover bound
(:mod:`scanrl.bounds.cover`), over the views' coverage model (:mod:`scanrl.bounds.views`)."""
from scanrl.bounds.beam import StepBound, best_running_area, fewest_steps
from scanrl.bounds.exact import ExactBound, exact_fewest

__all__ = ["ExactBound", "StepBound", "best_running_area", "exact_fewest", "fewest_steps"]

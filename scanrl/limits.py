"""The paper's episode limits, each defined once: the env, the runners, the training loop and the
benchmark's :class:`~benchmark.protocol.Protocol` take their defaults from here.

- ``TRAIN_STEPS``: a training episode is truncated after this many steps (``EnvConfig.max_steps``'s
  default, and the ``max_episode_steps`` the envs are registered with);
- ``EVAL_STEPS``: an evaluation episode's limit (solved = terminal within it);
- ``CURVE_STEPS``: the steps a coverage curve is scored over (AUC@30, coverage after 30 steps, a
  GenNBV episode).
"""
TRAIN_STEPS = 100
EVAL_STEPS = 50
CURVE_STEPS = 30

"""Scan-RL: a next-best-view policy environment on Houses3K (Peralta et al.).

``gymnasium.make("ScanRL-v0", house="BAT6_SETA_HOUSE44")`` (discrete actions) or
``"ScanRLContinuous-v0"``; see :class:`scanrl.env.ScanEnv`. Both are registered with
``max_episode_steps`` (:data:`scanrl.limits.TRAIN_STEPS`): the TimeLimit wrapper truncates.
"""
try:
    import gymnasium as gym
except ModuleNotFoundError:   # installed without the [rl] extra: the scanrl command says which to add
    gym = None

if gym is not None:
    from scanrl.limits import TRAIN_STEPS

    # Gymnasium's TimeLimit owns truncation under gymnasium.make (max_episode_steps=N sets it); the
    # env's own limit, EnvConfig.max_steps, is for envs built directly (vector envs, runners)
    for _id, _space in (("ScanRL-v0", "discrete"), ("ScanRLContinuous-v0", "continuous")):
        gym.register(id=_id, entry_point="scanrl.env:ScanEnv", max_episode_steps=TRAIN_STEPS,
                     kwargs={"action_space": _space, "truncate": False})

"""Scan-RL: a next-best-view policy environment on Houses3K (Peralta et al.).

``gymnasium.make("ScanRL-v0", house="BAT6_SETA_HOUSE44")`` (discrete actions) or
``"ScanRLContinuous-v0"``; see :class:`scanrl.env.ScanEnv`.
"""
try:
    import gymnasium as gym
except ModuleNotFoundError:   # installed without the [rl] extra: the scanrl command says which to add
    gym = None

if gym is not None:
    gym.register(id="ScanRL-v0", entry_point="scanrl.env:ScanEnv", kwargs={"action_space": "discrete"})
    gym.register(id="ScanRLContinuous-v0", entry_point="scanrl.env:ScanEnv", kwargs={"action_space": "continuous"})

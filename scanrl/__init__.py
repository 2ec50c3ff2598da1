"""Scan-RL: a next-best-view policy environment on Houses3K (Peralta et al.).

``gymnasium.make("ScanRL-v0", house="BAT6_SETA_HOUSE44")`` (discrete actions) or
``"ScanRLContinuous-v0"``; see :class:`scanrl.env.ScanEnv`.
"""
import gymnasium as gym

gym.register(id="ScanRL-v0", entry_point="scanrl.env:ScanEnv", kwargs={"action_space": "discrete"})
gym.register(id="ScanRLContinuous-v0", entry_point="scanrl.env:ScanEnv", kwargs={"action_space": "continuous"})

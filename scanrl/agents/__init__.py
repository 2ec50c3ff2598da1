"""The learned agents: training configs (:mod:`~scanrl.agents.runconfig`), the algorithms by
name (:mod:`~scanrl.agents.registry`; one package each: ``dqn``, ``ppo``, ``ddpg``), the
resumable training run (:mod:`~scanrl.agents.train`), policy files and their ONNX export.
Importing this package loads neither torch nor stable-baselines3."""

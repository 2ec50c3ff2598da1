"""The leaderboard: submitted ONNX policies validated and scored in a child process under limits
(``submission``, ``worker``, ``scoring``), kept as rows in SQLite that are never updated (``db``),
its page (``html``), and the service that takes submissions over HTTP (``server``, with its job
queue and tokens in ``jobs``, its ``runner`` processes and the participant's ``client``).
"""

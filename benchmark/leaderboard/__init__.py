"""The leaderboard: submitted ONNX policies validated, scored in a child process under limits,
and kept as rows in SQLite that are never updated; its static page.
"""

"""The typed error of a file or folder that cannot be used: :class:`PathProblem` carries the path
and the problem, and reads ``PATH: PROBLEM``, the one line a command prints for it. Each
package's own kind (a policy file, a dataset, a mesh to plan, a ceiling file) subclasses it."""
from __future__ import annotations

from pathlib import Path


class PathProblem(ValueError):
    """``path`` and what is wrong with it (``problem``)."""

    def __init__(self, path: str | Path, problem: str):
        self.path, self.problem = str(path), problem
        super().__init__(f"{path}: {problem}")

"""The package's extras and the modules each brings, so that a command run without the one it
needs says which to install instead of a traceback (:mod:`groundwork.command`).

The base install is the generator; see ``pyproject.toml`` for what each extra holds.
"""
from __future__ import annotations

#: Top-level module -> the extras that install it.
EXTRAS_OF_MODULE: dict[str, tuple[str, ...]] = {
    "pycolmap": ("qc",),
    "open3d": ("qc", "rl"),   # the ray-cast views of the QC and of the env
    **dict.fromkeys(("torch", "stable_baselines3", "gymnasium", "onnx", "onnxscript", "onnxruntime",
                     "tensorboard", "matplotlib"), ("rl",)),
    **dict.fromkeys(("fastapi", "uvicorn", "python_multipart", "multipart", "starlette"), ("serve",)),
    "ray": ("ray",),
    "embreex": ("perf",),
}


def missing_extra(exc: ModuleNotFoundError) -> str | None:
    """The one line that says which extra brings the missing module, None if no extra does
    (then the import error is a bug, not a missing extra)."""
    top = (exc.name or "").split(".")[0]
    extras = EXTRAS_OF_MODULE.get(top)
    if extras is None:
        return None
    names = " or ".join(f"[{e}]" for e in extras)
    return (f"this needs the {names} extra ({top} is not installed): pip install 'houses3k[{extras[0]}]' "
            "(or [all])")

"""The benchmark's training setups as files: ``benchmark/configs/NAME.toml``, each a table (or
a table of named tables) of :class:`~scanrl.agents.runconfig.TrainConfig` fields that a run
puts over what its command fills in (:func:`scanrl.agents.runconfig.with_settings`), so every
setup is data one schema checks, as ``scanrl train``'s bundled configs are."""
from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import tomllib

from scanrl.agents.runconfig import TrainConfig, check_settings, with_settings

SETUP_DIR = Path(str(resources.files("benchmark") / "configs"))


def setup_table(name: str) -> dict[str, Any]:
    """The table of ``benchmark/configs/NAME.toml``; errors name the file."""
    path = SETUP_DIR / f"{name}.toml"
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        known = ", ".join(sorted(p.stem for p in SETUP_DIR.glob("*.toml")))
        raise FileNotFoundError(f"{path}: no such benchmark setup (known: {known})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None


def apply_setup(cfg: TrainConfig, table: dict[str, Any], where: str) -> TrainConfig:
    """``cfg`` with a setup's ``table`` over it (a section's table replaces only the keys it
    gives); a key or type :class:`TrainConfig` does not take is a ValueError naming ``where``."""
    check_settings(table, where)
    return with_settings(cfg, table)

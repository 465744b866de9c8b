"""Find shipped data files (robots, testbeds, trees) by name, or take a user's path as given."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from bt_probe.errors import ConfigError

_KINDS = {"robots": ".toml", "testbeds": ".toml", "trees": ".xml"}


def data_dir(kind: str) -> Path:
    """The folder of shipped files of one kind inside the installed package."""
    if kind == "trees":  # the top-level trees/ folder, installed as bt_probe.trees
        return Path(str(resources.files("bt_probe.trees")))
    return Path(str(resources.files("bt_probe") / "data" / kind))


def shipped_names(kind: str) -> list[str]:
    """Names of the shipped files of one kind, without extension, sorted."""
    suffix = _KINDS[kind]
    return sorted(p.stem for p in data_dir(kind).glob(f"*{suffix}"))


def resolve(kind: str, name_or_path: str | os.PathLike[str]) -> Path:
    """A path for `name_or_path`: an existing file path, else the shipped file of that name."""
    candidate = Path(name_or_path)
    if candidate.is_file():
        return candidate
    suffix = _KINDS[kind]
    if candidate.suffix == "" and candidate.parent == Path("."):
        shipped = data_dir(kind) / f"{candidate.name}{suffix}"
        if shipped.is_file():
            return shipped
    names = ", ".join(shipped_names(kind)) or "none"
    raise ConfigError(
        candidate, None, f"no such file, and no shipped {kind[:-1]} of that name (shipped: {names})"
    )

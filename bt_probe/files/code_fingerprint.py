"""A fingerprint of the installed bt_probe code and data files.

A campaign records it, so that its runs are known to come from one version of the walk: a
campaign resumed after an upgrade, or a worker that runs other code, would otherwise mix two
walks in one table. The version number alone does not change between commits.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
from pathlib import Path

#: Packages installed from the repository's top-level folders (pyproject's package-dir): in an
#: editable install they live outside bt_probe's own folder.
_MAPPED = ("behaviours", "backends", "trees")


def _package_dir(name: str) -> Path:
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError(f"{name}: not an installed package")
    return Path(next(iter(spec.submodule_search_locations)))


def code_files() -> dict[str, Path]:
    """Every file of the installed package (its code, trees, robots, model), by its name
    inside the package ("bt_probe/walk/gait.py"): the same names installed or editable."""
    roots = {"bt_probe": _package_dir("bt_probe")}
    roots |= {f"bt_probe/{n}": _package_dir(f"bt_probe.{n}") for n in _MAPPED}
    files: dict[str, Path] = {}
    for prefix, root in roots.items():
        for path in root.rglob("*"):
            rel = path.relative_to(root)
            if path.is_file() and "__pycache__" not in rel.parts and path.suffix != ".pyc":
                files.setdefault(f"{prefix}/{rel.as_posix()}", path)
    return dict(sorted(files.items()))


@functools.cache
def code_fingerprint() -> str:
    """The first 12 hex digits of a SHA-256 over every file's name and bytes."""
    digest = hashlib.sha256()
    for name, path in code_files().items():
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:12]


def code_identity() -> dict[str, str]:
    """The installed version and the code's fingerprint, as a campaign records them."""
    try:
        version = importlib.metadata.version("bt-probe")
    except importlib.metadata.PackageNotFoundError:  # the sources on sys.path, not installed
        version = "not installed"
    return {"version": version, "code": code_fingerprint()}

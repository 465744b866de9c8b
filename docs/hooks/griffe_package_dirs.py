"""A Griffe extension: read bt_probe as setuptools lays it out, not as the checkout does.

`behaviours/`, `backends/` and `trees/` sit at the checkout's top level and install as
`bt_probe.behaviours`, `bt_probe.backends` and `bt_probe.trees` (`[tool.setuptools.package-dir]`
in pyproject.toml). Griffe reads packages from their directories, so without this it would
not find `bt_probe.behaviours` (nor resolve `bt_probe.WalkBehaviour`, which points there).
Once Griffe has loaded `bt_probe`, this visits each mapped directory, statically as Griffe
does, and hangs it under its dotted name. The mapping is read from pyproject.toml, so it is
the one the wheel and the editable install use.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import griffe

ROOT = Path(__file__).resolve().parents[2]


def package_dirs(root: Path = ROOT) -> dict[str, Path]:
    """Dotted package name -> its directory, for every package setuptools maps elsewhere."""
    pyproject = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    mapping = pyproject["tool"]["setuptools"].get("package-dir", {})
    return {
        name: root / directory
        for name, directory in mapping.items()
        if "." in name  # a top-level package is found by Griffe itself
    }


class SetuptoolsPackageDirs(griffe.Extension):
    """Attach each `package-dir` subpackage to its parent package once that is loaded."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        for dotted, directory in sorted(package_dirs().items()):
            parent_path, _, name = dotted.rpartition(".")
            if parent_path.split(".")[0] != pkg.name:
                continue
            parent = loader.modules_collection.get_member(parent_path)
            module = _visit_package(loader, name, directory, parent)
            loader.expand_exports(module)


def _visit_file(
    loader: griffe.GriffeLoader, name: str, path: Path, parent: griffe.Module
) -> griffe.Module:
    code = path.read_text(encoding="utf-8")
    loader.lines_collection[path] = code.splitlines()
    module = griffe.visit(
        name,
        filepath=path,
        code=code,
        extensions=loader.extensions,
        parent=parent,
        docstring_parser=loader.docstring_parser,
        docstring_options=loader.docstring_options,
        lines_collection=loader.lines_collection,
        modules_collection=loader.modules_collection,
    )
    parent.set_member(name, module)
    return module


def _visit_package(
    loader: griffe.GriffeLoader, name: str, directory: Path, parent: griffe.Module
) -> griffe.Module:
    package = _visit_file(loader, name, directory / "__init__.py", parent)
    for path in sorted(directory.iterdir()):
        if path.suffix == ".py" and path.name != "__init__.py":
            _visit_file(loader, path.stem, path, package)
        elif path.is_dir() and (path / "__init__.py").is_file():
            _visit_package(loader, path.name, path, package)
    return package

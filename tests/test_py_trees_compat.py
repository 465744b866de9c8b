"""The py_trees being tested is one bt_probe declares, and the compat shims behave alike on
every supported release (`make test` runs this on the newest and on the oldest one)."""

from __future__ import annotations

import importlib.metadata

import py_trees
import pytest
from packaging.requirements import Requirement
from packaging.version import Version
from py_trees.common import Status

from bt_probe.bt import py_trees_compat


def test_the_imported_py_trees_is_in_the_declared_range() -> None:
    declared = [
        Requirement(r)
        for r in importlib.metadata.requires("bt_probe") or []
        if Requirement(r).name.replace("_", "-") == "py-trees"
    ]
    assert len(declared) == 1, declared
    assert declared[0].specifier, "py_trees is declared without a version range"
    assert Version(py_trees_compat.version()) in declared[0].specifier


def test_version_is_the_imported_modules() -> None:
    # the metadata found first is the module imported (no other copy shadows it on the path)
    assert py_trees_compat.version() == py_trees.version.__version__


@pytest.mark.parametrize("cls", [py_trees_compat.PassThrough, py_trees_compat._PassThrough])
def test_pass_through_reflects_its_childs_status(cls: type) -> None:
    for status in (Status.SUCCESS, Status.FAILURE, Status.RUNNING):
        child = py_trees.behaviours.StatusQueue("c", queue=[status], eventually=status)
        node = cls("pass", child)
        node.tick_once()
        assert (node.status, child.status) == (status, status)

"""The backends a walk can run on, found through the `bt_probe.backends` entry-point group.

Every backend, ours included, is one class named by an entry point::

    [project.entry-points."bt_probe.backends"]
    mujoco = "my_package.mujoco_backend:MujocoBackend"

The class follows `bt_probe.robot.backend.Backend`. It may declare `OPTIONS` (the settings
it takes, which become command-line flags of `run`, `experiment`, `classifier dataset` and
`emulate`) and `CAPABILITIES` (the optional parts of the protocol it has). It is built with
`cls.create(testbed, seed=..., **options)` when it has a `create` classmethod, else with
`cls(testbed, seed=..., **options)`.

This module imports no backend: classes are loaded from their entry points on first use, so
commands that never build one (validate, render, nodes) pay nothing for them.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import metadata
from typing import TYPE_CHECKING, Any

from bt_probe.errors import RunError, import_failure
from bt_probe.robot.backend import CAPABILITY_METHODS, BackendOption, Capability

if TYPE_CHECKING:
    from bt_probe.model.testbed import Testbed
    from bt_probe.robot.backend import Backend

GROUP = "bt_probe.backends"


class BackendTableError(RunError):
    """A backend is unknown, fails to load, or is asked for something it does not have."""


@dataclass(frozen=True)
class BackendEntry:
    """One backend of the table: its name, where it comes from, and its class (loaded)."""

    name: str
    origin: str
    cls: type
    options: tuple[BackendOption, ...]
    capabilities: frozenset[Capability]
    description: str

    def option(self, name: str) -> BackendOption | None:
        return next((o for o in self.options if o.name == name), None)

    def has(self, *capabilities: Capability) -> bool:
        return all(c in self.capabilities for c in capabilities)

    def create(self, testbed: Testbed | None, seed: int, options: Mapping[str, Any]) -> Backend:
        """A backend for `testbed`, with `options` checked against `OPTIONS` and defaulted."""
        values = self.resolve_options(options)
        make = getattr(self.cls, "create", None)
        if callable(make):
            return make(testbed, seed=seed, **values)
        return self.cls(testbed, seed=seed, **values)

    def resolve_options(self, given: Mapping[str, Any]) -> dict[str, Any]:
        """Every option of this backend: the given value (checked) or the default."""
        unknown = sorted(set(given) - {o.name for o in self.options})
        if unknown:
            known = ", ".join(o.flag for o in self.options) or "none"
            raise BackendTableError(
                f"backend {self.name!r} takes no option {unknown[0]!r} (its options: {known})"
            )
        values: dict[str, Any] = {}
        for o in self.options:
            if o.name in given and given[o.name] is not None:
                values[o.name] = o.check(given[o.name], self.name)
            elif o.required:
                raise BackendTableError(f"--backend {self.name} needs {o.flag} ({o.help})")
            else:
                values[o.name] = o.default
        return values


def _describe(ep: metadata.EntryPoint) -> str:
    return f"backend '{ep.name} = {ep.value}' (entry point group {GROUP})"


def _entry(ep: metadata.EntryPoint) -> BackendEntry:
    try:
        cls = ep.load()
    except Exception as e:
        raise BackendTableError(import_failure(_describe(ep), e)) from None
    if not isinstance(cls, type):
        raise BackendTableError(f"{_describe(ep)} is not a class")
    options = tuple(getattr(cls, "OPTIONS", ()))
    for o in options:
        if not isinstance(o, BackendOption):
            raise BackendTableError(f"{_describe(ep)}: OPTIONS holds {o!r}, not a BackendOption")
    try:
        capabilities = frozenset(Capability(c) for c in getattr(cls, "CAPABILITIES", ()))
    except ValueError as e:
        raise BackendTableError(f"{_describe(ep)}: {e}") from None
    for c in capabilities:
        missing = [m for m in CAPABILITY_METHODS[c] if not callable(getattr(cls, m, None))]
        if missing:
            raise BackendTableError(
                f"{_describe(ep)} declares capability {c.value!r} but has no {missing[0]}()"
            )
    doc = (cls.__doc__ or "").strip().splitlines()
    dist = getattr(ep, "dist", None)
    return BackendEntry(
        ep.name,
        getattr(dist, "name", None) or ep.name,
        cls,
        options,
        capabilities,
        doc[0] if doc else "",
    )


@functools.cache
def _entry_points() -> dict[str, metadata.EntryPoint]:
    found: dict[str, metadata.EntryPoint] = {}
    for ep in sorted(metadata.entry_points(group=GROUP), key=lambda e: (e.name, e.value)):
        if ep.name in found and found[ep.name].value != ep.value:
            raise BackendTableError(
                f"two backends are named {ep.name!r}: {found[ep.name].value} and {ep.value}"
            )
        found[ep.name] = ep
    return found


def names() -> list[str]:
    """Every installed backend's name, sorted (nothing is imported)."""
    return sorted(_entry_points())


@functools.cache
def entry(name: str) -> BackendEntry:
    """The backend called `name`, its class loaded; a one-line error names the known ones."""
    eps = _entry_points()
    if name not in eps:
        raise BackendTableError(
            f"unknown backend {name!r} (available: {', '.join(sorted(eps)) or 'none'})"
        )
    return _entry(eps[name])


def entries() -> list[BackendEntry]:
    """Every installed backend, loaded, sorted by name."""
    return [entry(n) for n in names()]


def with_capabilities(*capabilities: Capability) -> list[str]:
    """Names of the backends that have every one of `capabilities`."""
    return [e.name for e in entries() if e.has(*capabilities)]


def require(name: str, *capabilities: Capability, purpose: str) -> BackendEntry:
    """The backend `name`, refusing it with one line when it lacks a capability `purpose`
    needs (e.g. "probe datasets need snapshot, region_material")."""
    e = entry(name)
    lacking = [c.value for c in capabilities if c not in e.capabilities]
    if lacking:
        able = ", ".join(with_capabilities(*capabilities)) or "none installed"
        raise BackendTableError(
            f"backend {name!r} cannot serve {purpose}: it has no {', '.join(lacking)} "
            f"(backends that can: {able})"
        )
    return e


def create(
    name: str, testbed: Testbed | None, seed: int = 0, options: Mapping[str, Any] | None = None
) -> Backend:
    """Build backend `name` for `testbed` with `options` (checked against its OPTIONS)."""
    return entry(name).create(testbed, seed, options or {})

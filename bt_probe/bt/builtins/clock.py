"""The backend's clock for the time-based built-ins (Timeout, Delay, Sleep).

BehaviorTree.CPP's timers run on wall time. bt_probe's run on the backend's clock instead, so a
simulated walk that runs faster (or slower) than real time still times out after the right
amount of *robot* time, and a test can advance a fake clock instead of sleeping.

A time-based node resolves its clock in `setup(**kwargs)`:

- `clock=`: a callable returning the time in seconds (a test's fake clock, say), else
- `robot=`: an object with a `.time` attribute in seconds (bt_probe's `Robot`, or a backend).

With neither, `setup` raises `ClockError` naming the node. A node ticked without `setup`
raises the same error on its first tick rather than falling back to wall time.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from bt_probe.errors import RunError

Clock = Callable[[], float]

__all__ = ["Clock", "ClockError", "clock_from_setup", "require_clock"]


class ClockError(RunError):
    """A time-based node has no backend clock (setup() got neither clock= nor robot=)."""


def clock_from_setup(kwargs: Mapping[str, Any], node_name: str) -> Clock:
    """The clock a time-based node uses, from the keyword arguments of its `setup()`.

    Args:
        kwargs: what `setup(**kwargs)` received.
        node_name: the node's name, for the error message.

    Returns:
        A callable returning the backend's time in seconds.

    Raises:
        ClockError: neither `clock=` nor `robot=` was given, or the one given is unusable.
    """
    clock = kwargs.get("clock")
    if clock is not None:
        if not callable(clock):
            raise ClockError(
                f"{node_name}: setup(clock=...) must be a callable returning seconds, "
                f"got {type(clock).__name__}"
            )
        return clock
    robot = kwargs.get("robot")
    if robot is not None:
        if not hasattr(robot, "time"):
            raise ClockError(
                f"{node_name}: setup(robot=...) has no .time attribute to use as the clock "
                f"(got {type(robot).__name__})"
            )
        return lambda: float(robot.time)
    raise ClockError(
        f"{node_name}: needs the backend's clock: call setup(clock=<callable returning seconds>) "
        f"or setup(robot=<object with .time>)"
    )


def require_clock(clock: Clock | None, node_name: str) -> Clock:
    """`clock`, or a ClockError saying the node was ticked before `setup()` gave it one."""
    if clock is None:
        raise ClockError(
            f"{node_name}: ticked before setup(): it needs setup(clock=...) or setup(robot=...) "
            f"to read the backend's clock"
        )
    return clock

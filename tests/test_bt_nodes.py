"""The BehaviorTree.CPP v4 built-ins (bt_probe.bt.builtins), tick by tick, as BT.CPP documents them.

Tiny trees of `Scripted` leaves (a status per tick, counting ticks, starts and halts) ticked
with `tick_once()` or a py_trees BehaviourTree. Time-based nodes run on a `FakeClock` the test
advances: nothing here sleeps.
"""

from __future__ import annotations

import py_trees
import pytest
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins import (
    RUN_ONCE_SKIPPED,
    AlwaysFailure,
    AlwaysSuccess,
    BuiltinNodeType,
    ClockError,
    Delay,
    Fallback,
    ForceFailure,
    ForceSuccess,
    IfThenElse,
    Inverter,
    KeepRunningUntilFailure,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    Repeat,
    RetryUntilSuccessful,
    RunOnce,
    Sequence,
    SequenceWithMemory,
    SetBlackboard,
    Sleep,
    Timeout,
    UnsetBlackboard,
    WhileDoElse,
    builtin_types,
    clock_from_setup,
    validate_children,
)
from bt_probe.bt.builtins.decorators import MAX_SYNC_LOOPS
from bt_probe.bt.ports import PortError
from bt_probe.testing import blackboard, set_blackboard

S, F, R, INVALID = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.INVALID
_CODES = {"S": S, "F": F, "R": R}


class Scripted(Behaviour):
    """Returns `script`'s statuses one per tick ("S", "F", "R"), then repeats the last one.

    Counts `ticks` (updates), `inits` (initialise calls) and `halts` (terminate(INVALID)
    while RUNNING: the parent stopped it mid-run).
    """

    def __init__(self, name: str, script: str) -> None:
        super().__init__(name)
        self.script = [_CODES[c] for c in script]
        self.ticks = 0
        self.inits = 0
        self.halts = 0

    def initialise(self) -> None:
        self.inits += 1

    def update(self) -> Status:
        status = self.script[min(self.ticks, len(self.script) - 1)]
        self.ticks += 1
        return status

    def terminate(self, new_status: Status) -> None:
        if new_status == INVALID and self.status == R:
            self.halts += 1


class FakeClock:
    """A backend clock the test advances by hand (seconds)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def advance_ms(self, ms: float) -> None:
        self.now += ms / 1000.0


@pytest.fixture(autouse=True)
def _clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def tick(root: Behaviour) -> Status:
    root.tick_once()
    return root.status


def run(root: Behaviour, n: int) -> list[Status]:
    return [tick(root) for _ in range(n)]


def setup(root: Behaviour, **kwargs) -> Behaviour:
    for node in root.iterate():
        node.setup(**kwargs)
    return root


# ------------------------------------------------------------------------------------------
# Sequences


def test_sequence_resumes_running_child_and_restarts_after_failure():
    a, b, c = Scripted("a", "S"), Scripted("b", "RFS"), Scripted("c", "S")
    seq = Sequence("seq", [a, b, c])
    assert tick(seq) == R and (a.ticks, b.ticks) == (1, 1)
    assert tick(seq) == F and (a.ticks, b.ticks, c.ticks) == (1, 2, 0)  # resumed at b
    assert tick(seq) == S and (a.ticks, b.ticks, c.ticks) == (2, 3, 1)  # restarted at a


def test_reactive_sequence_reticks_from_first_child_every_tick():
    a, b, c = Scripted("a", "S"), Scripted("b", "RFS"), Scripted("c", "S")
    seq = ReactiveSequence("rseq", [a, b, c])
    assert tick(seq) == R
    assert tick(seq) == F and (a.ticks, b.ticks) == (2, 2)
    assert tick(seq) == S and (a.ticks, b.ticks, c.ticks) == (3, 3, 1)


def test_sequence_with_memory_resumes_at_the_failed_child():
    a, b, c = Scripted("a", "S"), Scripted("b", "RFS"), Scripted("c", "S")
    seq = SequenceWithMemory("mseq", [a, b, c])
    assert tick(seq) == R
    assert tick(seq) == F and (a.ticks, b.ticks) == (1, 2)
    # next tick: b again, a is not re-ticked
    assert tick(seq) == S and (a.ticks, b.ticks, c.ticks) == (1, 3, 1)
    # after a full success it starts from the first child again
    assert tick(seq) == S and (a.ticks, b.ticks, c.ticks) == (2, 4, 2)


def test_sequence_with_memory_halted_resumes_where_it_was():
    # BT.CPP's SequenceWithMemory::halt keeps current_child_idx_
    a, b = Scripted("a", "S"), Scripted("b", "R")
    seq = SequenceWithMemory("mseq", [a, b])
    assert tick(seq) == R
    seq.stop(INVALID)
    assert b.halts == 1
    assert tick(seq) == R and (a.ticks, b.ticks) == (1, 2)


def test_reactive_sequence_halts_running_child_when_earlier_fails():
    cond, act = Scripted("cond", "SF"), Scripted("act", "R")
    seq = ReactiveSequence("rseq", [cond, act])
    assert tick(seq) == R and act.halts == 0
    assert tick(seq) == F
    assert act.halts == 1 and act.status == INVALID


def test_reactive_sequence_halts_later_running_child_when_earlier_runs():
    first, second = Scripted("first", "SR"), Scripted("second", "R")
    seq = ReactiveSequence("rseq", [first, second])
    assert tick(seq) == R and second.status == R
    assert tick(seq) == R and second.halts == 1 and second.ticks == 1


def test_sequence_halt_stops_running_child():
    a, b = Scripted("a", "S"), Scripted("b", "R")
    seq = Sequence("seq", [a, b])
    tick(seq)
    seq.stop(INVALID)
    assert b.halts == 1
    assert tick(seq) == R and a.ticks == 2  # a halted Sequence restarts from the first child


# ------------------------------------------------------------------------------------------
# Fallbacks


def test_fallback_resumes_running_child():
    a, b = Scripted("a", "F"), Scripted("b", "RS")
    fb = Fallback("fb", [a, b])
    assert tick(fb) == R
    assert tick(fb) == S and (a.ticks, b.ticks) == (1, 2)
    assert tick(fb) == S and (a.ticks, b.ticks) == (2, 3)  # restarts after finishing


def test_fallback_fails_when_all_fail_and_restarts():
    a, b = Scripted("a", "F"), Scripted("b", "F")
    fb = Fallback("fb", [a, b])
    assert run(fb, 2) == [F, F] and (a.ticks, b.ticks) == (2, 2)


def test_reactive_fallback_reticks_first_child_and_halts_lower_priority():
    a, b = Scripted("a", "FFS"), Scripted("b", "R")
    fb = ReactiveFallback("rfb", [a, b])
    assert tick(fb) == R
    assert tick(fb) == R and (a.ticks, b.ticks, b.halts) == (2, 2, 0)
    assert tick(fb) == S and a.ticks == 3 and b.ticks == 2 and b.halts == 1


# ------------------------------------------------------------------------------------------
# Parallel


def test_parallel_defaults_all_must_succeed_and_finished_children_are_not_reticked():
    c0, c1, c2 = Scripted("c0", "S"), Scripted("c1", "RRS"), Scripted("c2", "RS")
    par = Parallel("par", [c0, c1, c2])
    assert tick(par) == R
    assert tick(par) == R and (c0.ticks, c1.ticks, c2.ticks) == (1, 2, 2)
    assert tick(par) == S and (c0.ticks, c1.ticks, c2.ticks) == (1, 3, 2)


def test_parallel_default_failure_count_one_fails_mid_tick_and_halts_the_rest():
    c0, c1, c2 = Scripted("c0", "R"), Scripted("c1", "F"), Scripted("c2", "R")
    par = Parallel("par", [c0, c1, c2])
    assert tick(par) == F
    assert c0.halts == 1  # halted
    assert c2.ticks == 0  # BT.CPP checks after each child: c2 is never ticked


def test_parallel_two_of_three_succeeds_and_halts_the_running_one():
    c0, c1, c2 = Scripted("c0", "S"), Scripted("c1", "R"), Scripted("c2", "S")
    par = Parallel("par", [c0, c1, c2], success_count=2)
    assert tick(par) == S
    assert c1.halts == 1 and c1.status == INVALID


def test_parallel_minus_two_means_all_but_one():
    c0, c1, c2 = Scripted("c0", "R"), Scripted("c1", "S"), Scripted("c2", "S")
    par = Parallel("par", [c0, c1, c2], success_count=-2, failure_count=-1)
    assert tick(par) == S and c0.halts == 1


def test_parallel_failure_count_reached_while_others_running():
    c0, c1, c2 = Scripted("c0", "F"), Scripted("c1", "R"), Scripted("c2", "RF")
    par = Parallel("par", [c0, c1, c2], success_count=1, failure_count=2)
    assert tick(par) == R
    assert tick(par) == F
    assert c1.halts == 1 and c0.ticks == 1  # c0 finished: not ticked again


def test_parallel_fails_as_soon_as_success_is_unreachable():
    # success_count -1 (all 3) and failure_count 2: one failure already makes 3 successes
    # impossible, so BT.CPP fails before failure_count is reached.
    c0, c1, c2 = Scripted("c0", "R"), Scripted("c1", "F"), Scripted("c2", "R")
    par = Parallel("par", [c0, c1, c2], success_count=-1, failure_count=2)
    assert tick(par) == F
    assert c0.halts == 1 and c2.ticks == 0


def test_parallel_restarts_all_children_after_finishing():
    c0, c1 = Scripted("c0", "S"), Scripted("c1", "RS")
    par = Parallel("par", [c0, c1])
    assert run(par, 2) == [R, S]
    assert tick(par) == S and c0.ticks == 2


def test_parallel_count_from_blackboard_and_runtime_check():
    set_blackboard(need=1)
    c0, c1 = Scripted("c0", "R"), Scripted("c1", "S")
    par = Parallel("par", [c0, c1], success_count="{need}")
    assert tick(par) == S and c0.halts == 1
    set_blackboard(need=3)
    with pytest.raises(PortError, match="success_count=3"):
        tick(par)


def test_validate_children_reports_parallel_counts_larger_than_children():
    assert validate_children("Parallel", {"success_count": 3}, 3) is None
    assert validate_children("Parallel", {}, 1) is None
    assert validate_children("Parallel", {"success_count": -1, "failure_count": -1}, 2) is None
    assert "success_count=4" in validate_children("Parallel", {"success_count": 4}, 3)
    assert "failure_count=3" in validate_children("Parallel", {"failure_count": 3}, 2)
    assert validate_children("Parallel", {"success_count": "{k}"}, 1) is None
    par_type = next(t for t in builtin_types() if t.name == "Parallel")
    assert isinstance(par_type, BuiltinNodeType)
    assert par_type.check({"success_count": 5}, 2) is not None


def test_validate_children_checks_arity():
    assert validate_children("Inverter", {}, 2) == "Inverter takes exactly 1 child, got 2"
    assert validate_children("Sequence", {}, 0) == "Sequence takes at least 1 child, got 0"
    assert "2 to 3" in validate_children("IfThenElse", {}, 1)
    assert "exactly 0 children" in validate_children("Sleep", {"msec": 1}, 1)
    assert validate_children("Sequence", {}, 5) is None
    assert validate_children("NotABuiltin", {}, 9) is None


# ------------------------------------------------------------------------------------------
# RetryUntilSuccessful and Repeat


def test_retry_fails_after_exactly_n_synchronous_attempts_in_one_tick():
    child = Scripted("child", "F")
    retry = RetryUntilSuccessful("retry", child, num_attempts=3)
    assert tick(retry) == F
    assert child.ticks == 3 and child.inits == 3


def test_retry_succeeds_within_one_tick():
    child = Scripted("child", "FFS")
    retry = RetryUntilSuccessful("retry", child, num_attempts=3)
    assert tick(retry) == S and child.ticks == 3


def test_retry_yields_running_and_keeps_the_attempt_count():
    child = Scripted("child", "RFRF")
    retry = RetryUntilSuccessful("retry", child, num_attempts=2)
    assert tick(retry) == R and child.ticks == 1
    assert tick(retry) == R and child.ticks == 3  # F (attempt 1), retried at once: R
    assert tick(retry) == F and child.ticks == 4  # F (attempt 2) -> out of attempts


def test_retry_forever():
    child = Scripted("child", "F" * 50 + "S")
    retry = RetryUntilSuccessful("retry", child, num_attempts=-1)
    assert tick(retry) == S and child.ticks == 51


def test_retry_forever_with_always_failing_child_does_not_hang():
    child = Scripted("child", "F")
    retry = RetryUntilSuccessful("retry", child, num_attempts=-1)
    assert tick(retry) == R and child.ticks == MAX_SYNC_LOOPS
    assert tick(retry) == R and child.ticks == 2 * MAX_SYNC_LOOPS


def test_retry_zero_attempts_fails_without_ticking():
    child = Scripted("child", "S")
    assert tick(RetryUntilSuccessful("retry", child, num_attempts=0)) == F
    assert child.ticks == 0


def test_retry_attempts_from_blackboard():
    set_blackboard(tries=2)
    child = Scripted("child", "F")
    assert tick(RetryUntilSuccessful("retry", child, num_attempts="{tries}")) == F
    assert child.ticks == 2


def test_retry_resets_count_on_restart():
    child = Scripted("child", "FS")
    retry = RetryUntilSuccessful("retry", child, num_attempts=2)
    assert tick(retry) == S and child.ticks == 2
    child.script = [F]
    assert tick(retry) == F and child.ticks == 4  # a fresh count of 2


def test_repeat_counts_synchronous_successes_in_one_tick():
    child = Scripted("child", "S")
    assert tick(Repeat("rep", child, num_cycles=3)) == S
    assert child.ticks == 3


def test_repeat_fails_on_first_failure():
    child = Scripted("child", "SF")
    assert tick(Repeat("rep", child, num_cycles=5)) == F and child.ticks == 2


def test_repeat_yields_running_and_resumes_the_count():
    child = Scripted("child", "SRSS")
    rep = Repeat("rep", child, num_cycles=3)
    assert tick(rep) == R and child.ticks == 2
    assert tick(rep) == S and child.ticks == 4


def test_repeat_forever_until_failure():
    child = Scripted("child", "SSSF")
    assert tick(Repeat("rep", child, num_cycles=-1)) == F and child.ticks == 4


def test_repeat_zero_cycles_succeeds_without_ticking():
    child = Scripted("child", "F")
    assert tick(Repeat("rep", child, num_cycles=0)) == S and child.ticks == 0


# ------------------------------------------------------------------------------------------
# Timeout, Delay, Sleep (on a fake backend clock)


def test_timeout_halts_running_child_and_fails_on_backend_clock():
    clock = FakeClock()
    child = Scripted("child", "R")
    to = setup(Timeout("to", child, msec=100), clock=clock)
    assert tick(to) == R
    clock.advance_ms(99)
    assert tick(to) == R and child.halts == 0
    clock.advance_ms(1)
    assert tick(to) == F
    assert child.halts == 1 and child.ticks == 2  # not ticked on the timed-out tick


def test_timeout_passes_child_result_before_the_deadline_and_restarts_timer():
    clock = FakeClock()
    child = Scripted("child", "RS")
    to = setup(Timeout("to", child, msec=100), clock=clock)
    assert tick(to) == R
    clock.advance_ms(60)
    assert tick(to) == S
    child.script = [R]
    clock.advance_ms(60)  # 120 ms since the first start, but the timer restarted
    assert tick(to) == R
    clock.advance_ms(60)
    assert tick(to) == R
    clock.advance_ms(40)
    assert tick(to) == F and child.halts == 1


def test_timeout_zero_never_times_out():
    # BT.CPP arms its timer only for msec > 0
    clock = FakeClock()
    child = Scripted("child", "R")
    to = setup(Timeout("to", child, msec=0), clock=clock)
    for _ in range(3):
        assert tick(to) == R
        clock.advance_ms(1000)


def test_timeout_uses_robot_time_in_a_behaviour_tree():
    class Robot:
        time = 10.0

    robot = Robot()
    child = Scripted("child", "R")
    tree = py_trees.trees.BehaviourTree(Timeout("to", child, msec=50))
    tree.setup(robot=robot)
    tree.tick()
    robot.time = 10.049
    tree.tick()
    assert tree.root.status == R
    robot.time = 10.05
    tree.tick()
    assert tree.root.status == F and child.halts == 1


def test_timed_nodes_need_a_clock():
    with pytest.raises(ClockError, match="Timeout 'to'"):
        Timeout("to", Scripted("c", "R"), msec=5).setup()
    with pytest.raises(ClockError, match="Sleep 'nap'"):
        Sleep("nap", msec=5).setup(detector=None)
    with pytest.raises(ClockError, match="ticked before setup"):
        tick(Delay("d", Scripted("c", "S"), delay_msec=5))
    with pytest.raises(ClockError, match="callable"):
        clock_from_setup({"clock": 3.0}, "X")


def test_delay_runs_then_ticks_child():
    clock = FakeClock()
    child = Scripted("child", "RS")
    delay = setup(Delay("d", child, delay_msec=100), clock=clock)
    assert tick(delay) == R and child.ticks == 0
    clock.advance_ms(99.5)
    assert tick(delay) == R and child.ticks == 0
    clock.advance_ms(0.5)
    assert tick(delay) == R and child.ticks == 1  # delay over: child ticked, RUNNING
    assert tick(delay) == S and child.ticks == 2
    assert tick(delay) == R and child.ticks == 2  # a new start waits again


def test_sleep_on_backend_clock():
    clock = FakeClock()
    nap = setup(Sleep("nap", msec=100), clock=clock)
    assert tick(nap) == R
    clock.advance_ms(50)
    assert tick(nap) == R
    clock.advance_ms(50)
    assert tick(nap) == S
    assert tick(nap) == R  # restarted: waits the whole time again


def test_sleep_zero_succeeds_at_once_and_halt_restarts():
    clock = FakeClock()
    assert tick(setup(Sleep("z", msec=0), clock=clock)) == S
    nap = setup(Sleep("nap", msec=100), clock=clock)
    tick(nap)
    clock.advance_ms(80)
    nap.stop(INVALID)
    assert tick(nap) == R
    clock.advance_ms(80)
    assert tick(nap) == R


def test_sleep_msec_from_blackboard_is_validated():
    set_blackboard(wait=-5)
    nap = setup(Sleep("nap", msec="{wait}"), clock=FakeClock())
    with pytest.raises(PortError, match="minimum"):
        tick(nap)


# ------------------------------------------------------------------------------------------
# RunOnce, KeepRunningUntilFailure, Force*, Inverter


def test_run_once_then_skip_returns_success_as_skipped():
    child = Scripted("child", "RF")
    once = RunOnce("once", child)
    assert run(once, 2) == [R, F]
    assert tick(once) == RUN_ONCE_SKIPPED == S
    assert once.skipped and child.ticks == 2
    assert tick(once) == S and child.ticks == 2


def test_run_once_without_skip_returns_stored_result():
    child = Scripted("child", "F")
    once = RunOnce("once", child, then_skip=False)
    assert run(once, 3) == [F, F, F]
    assert child.ticks == 1 and not once.skipped


def test_run_once_under_a_sequence_initialises_once():
    init, work = Scripted("init", "S"), Scripted("work", "S")
    seq = Sequence("seq", [RunOnce("once", init), work])
    assert run(seq, 3) == [S, S, S]
    assert init.ticks == 1 and work.ticks == 3


def test_run_once_survives_a_halt():
    child = Scripted("child", "RS")
    once = RunOnce("once", child)
    tick(once)
    once.stop(INVALID)
    assert child.halts == 1
    assert run(once, 2) == [S, S] and child.ticks == 2


def test_keep_running_until_failure():
    child = Scripted("child", "SSF")
    keep = KeepRunningUntilFailure("keep", child)
    assert run(keep, 3) == [R, R, F]
    assert child.inits == 3  # the child restarted after each success


def test_force_success_failure_and_inverter_pass_running_through():
    assert run(ForceSuccess("fs", Scripted("c", "RF")), 2) == [R, S]
    assert run(ForceFailure("ff", Scripted("c", "RS")), 2) == [R, F]
    assert run(Inverter("inv", Scripted("c", "RSF")), 3) == [R, F, S]


def test_decorator_halt_stops_running_child():
    child = Scripted("child", "R")
    inv = Inverter("inv", child)
    tick(inv)
    inv.stop(INVALID)
    assert child.halts == 1


# ------------------------------------------------------------------------------------------
# IfThenElse, WhileDoElse


def test_if_then_else_does_not_recheck_condition_while_branch_runs():
    cond, then, other = Scripted("cond", "SF"), Scripted("then", "RS"), Scripted("else", "S")
    ite = IfThenElse("ite", [cond, then, other])
    assert tick(ite) == R
    assert tick(ite) == S and cond.ticks == 1 and other.ticks == 0
    assert tick(ite) == S and cond.ticks == 2 and other.ticks == 1
    assert tick(IfThenElse("ite2", [Scripted("c", "F"), Scripted("t", "S")])) == F


def test_while_do_else_rechecks_condition_and_halts_other_branch():
    cond, do, other = Scripted("cond", "SF"), Scripted("do", "R"), Scripted("else", "R")
    wde = WhileDoElse("wde", [cond, do, other])
    assert tick(wde) == R
    assert tick(wde) == R and do.halts == 1 and other.ticks == 1
    two = WhileDoElse("w2", [Scripted("c", "SF"), (d := Scripted("d", "R"))])
    assert run(two, 2) == [R, F] and d.halts == 1


# ------------------------------------------------------------------------------------------
# Leaves


def test_always_success_and_failure():
    assert tick(AlwaysSuccess("yes")) == S
    assert tick(AlwaysFailure("no")) == F


def test_set_blackboard_literal_bare_key():
    assert tick(SetBlackboard("set", value="42", output_key="the_answer")) == S
    assert blackboard("the_answer") == "42"


def test_set_blackboard_copies_typed_value_from_reference():
    set_blackboard(src=1.5)
    assert tick(SetBlackboard("copy", value="{src}", output_key="dst")) == S
    assert blackboard("dst") == 1.5


def test_set_blackboard_converts_to_existing_type_and_accepts_braced_key():
    set_blackboard(count=3)
    assert tick(SetBlackboard("set", value="7", output_key="{count}")) == S
    assert blackboard("count") == 7
    with pytest.raises(PortError, match="int"):
        tick(SetBlackboard("bad", value="seven", output_key="count"))


def test_set_blackboard_missing_source_is_an_error():
    with pytest.raises(PortError, match="nope"):
        tick(SetBlackboard("copy", value="{nope}", output_key="dst"))


def test_unset_blackboard():
    set_blackboard(gone=1)
    assert tick(UnsetBlackboard("unset", key="gone")) == S
    with pytest.raises(KeyError):
        blackboard("gone")


# ------------------------------------------------------------------------------------------
# The node types


def test_builtin_types_cover_bt_cpp_builtins_with_ports_and_arity():
    types = {t.name: t for t in builtin_types()}
    assert len(types) == len(builtin_types())
    for name in [
        "Sequence",
        "ReactiveSequence",
        "SequenceWithMemory",
        "Fallback",
        "ReactiveFallback",
        "Parallel",
        "IfThenElse",
        "WhileDoElse",
        "Inverter",
        "ForceSuccess",
        "ForceFailure",
        "RetryUntilSuccessful",
        "Repeat",
        "Timeout",
        "Delay",
        "RunOnce",
        "KeepRunningUntilFailure",
        "AlwaysSuccess",
        "AlwaysFailure",
        "SetBlackboard",
        "Sleep",
    ]:
        t = types[name]
        assert t.description and "\n" not in t.description
        if t.kind == "Control":
            assert t.min_children >= 1
        elif t.kind == "Decorator":
            assert (t.min_children, t.max_children) == (1, 1)
        else:
            assert (t.kind, t.min_children, t.max_children) == ("Action", 0, 0)
    assert (types["Sequence"].min_children, types["Sequence"].max_children) == (1, None)
    msec = types["Timeout"].port("msec")
    assert (msec.type, msec.minimum, msec.required) == (int, 0, True)
    with pytest.raises(PortError):
        msec.parse_literal("-1")
    par = types["Parallel"]
    assert (par.port("success_count").default, par.port("failure_count").default) == (-1, 1)
    assert types["RetryUntilSuccessful"].port("num_attempts").minimum == -1
    assert types["RunOnce"].port("then_skip").default is True
    assert types["Delay"].port("delay_msec").type is int


def test_factories_build_behaviours_from_parsed_ports():
    types = {t.name: t for t in builtin_types()}
    leaf = Scripted("leaf", "F")
    retry = types["RetryUntilSuccessful"].factory("r", {"num_attempts": 2}, [leaf])
    assert isinstance(retry, RetryUntilSuccessful) and retry.name == "r"
    par = types["Parallel"].factory("p", {"success_count": 1}, [retry, Scripted("b", "R")])
    assert tick(par) == F and leaf.ticks == 2
    sleep = types["Sleep"].factory("", {"msec": 5}, [])
    assert isinstance(sleep, Sleep) and sleep.name == "Sleep"
    with pytest.raises(ValueError, match="exactly 1"):
        types["Inverter"].factory("i", {}, [])

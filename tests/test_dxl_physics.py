"""The servo emulator's physics mode: the emulated servos' joints are a PyBullet robot's.

Unit tests drive a `ServoBus` in process with a stand-in joint model (the lock-step contract:
which writes advance the clock, what the joints are asked for, how readings are shown). The
process tests start `python -m bt_probe.dxl.emulator --physics pybullet` and talk to it with
the real dynamixel_sdk only, as the servo backend will: the robot stands at the walk's start
pose, each goal write is one control period of physics, the currents carry the body, faults
still work, and ground truth is written on exit.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

dxl = pytest.importorskip("dynamixel_sdk")
pytest.importorskip("bt_probe.backends.pybullet_sim")  # imports pybullet quietly

from dxl_helpers import Client, signed, start_emulator, stop_emulator  # noqa: E402

from bt_probe.backends.pybullet_sim import PHYSICS_HZ  # noqa: E402
from bt_probe.dxl import protocol as p  # noqa: E402
from bt_probe.dxl.emulator import ServoBus  # noqa: E402
from bt_probe.dxl.joints import JointGoal  # noqa: E402
from bt_probe.dxl.units import COUNTS_PER_RAD, CURRENT_UNIT_MA  # noqa: E402
from bt_probe.model.kinematics import LegKinematics  # noqa: E402
from bt_probe.model.robot_description import load_robot  # noqa: E402
from bt_probe.model.testbed import load_testbed  # noqa: E402
from bt_probe.run.runner import RunSpec, prepare  # noqa: E402
from bt_probe.walk.gait import start_pose  # noqa: E402

DESC = load_robot("hexapod")
IDS = [j.servo_id for leg in DESC.legs for j in leg.joints]
JOINT = {j.servo_id: j for leg in DESC.legs for j in leg.joints}
OK = dxl.COMM_SUCCESS
#: The backend's control period: the robot's, rounded to whole 240 Hz physics steps.
PERIOD = max(1, round(DESC.control_period * PHYSICS_HZ)) / PHYSICS_HZ


# ------------------------------------------------------------------ the hook, in process


class FakeJoints:
    """A stand-in joint model: records the goals, reports fixed readings, a settable clock."""

    def __init__(self, reading: tuple[float, float, float] = (2100.4, 409.6, 336.0)) -> None:
        self.time = 0.0
        self.calls: list[dict[int, JointGoal]] = []
        self.reading = reading

    def apply_goals(self, goals: dict[int, JointGoal]) -> None:
        self.calls.append(dict(goals))
        self.time += PERIOD

    def present(self, servo_id: int) -> tuple[float, float, float]:
        return self.reading


def _sync_write(address: int, values: dict[int, bytes]) -> bytes:
    length = len(next(iter(values.values())))
    params = bytes([address & 0xFF, address >> 8, length, 0])
    params += b"".join(bytes([sid]) + data for sid, data in values.items())
    return p.instruction_packet(p.BROADCAST_ID, p.SYNC_WRITE, params)


def _goal(value: int) -> bytes:
    return value.to_bytes(4, "little", signed=True)


def test_only_goal_position_writes_advance_the_joints():
    joints = FakeJoints()
    bus = ServoBus({1: 2048, 2: 2048}, joints=joints)
    bus.feed(_sync_write(116, {1: _goal(2000), 2: _goal(2100)}))
    assert len(joints.calls) == 1
    assert [joints.calls[0][s].position for s in (1, 2)] == [2000, 2100]
    bus.feed(_sync_write(65, {1: b"\x01", 2: b"\x01"}))  # LED: no period
    bus.feed(p.instruction_packet(1, p.WRITE, bytes([116, 0]) + _goal(1990)))  # unicast: none
    assert len(joints.calls) == 1
    # a bulk write that carries a goal position among other items
    bulk = bytes([1, 65, 0, 1, 0, 0]) + bytes([2, 116, 0, 4, 0]) + _goal(2200)
    bus.feed(p.instruction_packet(p.BROADCAST_ID, p.BULK_WRITE, bulk))
    assert len(joints.calls) == 2 and joints.calls[1][2].position == 2200
    assert joints.calls[1][1].position == 1990  # the unicast goal is applied with the period
    # indirect data 1-4 mapped onto Goal Position: a write there is a goal write too
    for sid in (1, 2):
        for k in range(4):
            bus.feed(p.instruction_packet(sid, p.WRITE, bytes([168 + 2 * k, 0, 116 + k, 0])))
    bus.feed(_sync_write(224, {1: _goal(1800), 2: _goal(1900)}))
    assert len(joints.calls) == 3 and joints.calls[2][1].position == 1800
    assert bus.servos[1].get("goal_position") == 1800


def test_readings_tick_torque_and_faults_on_the_simulated_clock():
    joints = FakeJoints()
    faults = ["id=2:freeze", "id=1:load=100@t=0.05", "id=2:silent@t=0.1"]
    bus = ServoBus({1: 2048, 2: 2048}, faults, joints=joints)
    bus.step()
    s1 = bus.servos[1]
    assert s1.get("present_position") == 2100 and s1.get("present_velocity") == 26
    assert s1.get("present_current") == 0  # torque off: no current
    assert joints.calls == [] and s1.get("realtime_tick") == 0
    bus.feed(p.instruction_packet(1, p.WRITE, bytes([64, 0, 1])))
    bus.feed(_sync_write(116, {1: _goal(2000), 2: _goal(2500)}))
    goals = joints.calls[-1]
    assert goals[1] == JointGoal(2000, pytest.approx(210 * 0.229 / 60 * 4096), True)
    assert goals[2].torque is False  # torque off: limp
    assert goals[2].position == 2048  # frozen: held where it shows
    assert s1.get("present_current") == round(336.0 / CURRENT_UNIT_MA)
    assert bus.servos[2].get("present_position") == 2048  # frozen reading
    assert s1.get("realtime_tick") == round(PERIOD * 1000)
    for _ in range(4):
        bus.feed(_sync_write(116, {1: _goal(2000)}))
    assert s1.get("present_current") == round(100 / CURRENT_UNIT_MA)  # load fault from 0.05 s
    assert s1.get("realtime_tick") == round(5 * PERIOD * 1000)
    assert bus.feed(p.instruction_packet(2, p.PING)) == []  # silent from 0.1 s (sim time)
    assert bus.stats["periods"] == 5


def test_start_pose_is_the_runners():
    for testbed, gait, stance, offset in (
        ("flat", None, None, (0.0, 0.0)),
        ("experiment-a", "backward", "symmetric", (0.01, -0.02)),
    ):
        sp = start_pose(DESC, load_testbed(testbed), gait, stance, offset)
        spec = RunSpec(testbed=testbed, gait=gait, stance=stance, start_offset=offset)
        walk = prepare(spec)
        for mine, runners in zip(sp.q, walk.robot.q, strict=True):
            np.testing.assert_array_equal(mine, runners)
        assert sp.body == walk.robot.body


# ------------------------------------------------------------------ the emulator process


class Rig:
    """One physics-mode emulator and an SDK client that writes goals and reads back."""

    def __init__(self, proc: subprocess.Popen, path: str, truth: Path) -> None:
        self.proc, self.truth = proc, truth
        self.client = Client(path, slack_ms=1000.0)
        self.periods = 0
        self.torque = False
        self.goal: dict[int, int] = {}
        self.reader = dxl.GroupSyncRead(self.client.port, self.client.ph, 126, 10)
        for sid in IDS:
            self.reader.addParam(sid)

    def read(self) -> dict[int, tuple[int, int, int]]:
        """{ID: (present position, velocity, current)} in raw units."""
        assert self.reader.txRxPacket() == OK
        g = self.reader.getData
        return {
            s: (signed(g(s, 132, 4), 4), signed(g(s, 128, 4), 4), signed(g(s, 126, 2), 2))
            for s in IDS
        }

    def cycle(self, n: int = 1) -> dict[int, tuple[int, int, int]]:
        """n control periods, each one goal sync write then one sync read (as a backend does)."""
        for _ in range(n):
            sw = dxl.GroupSyncWrite(self.client.port, self.client.ph, 116, 4)
            for sid in IDS:
                sw.addParam(sid, list(_goal(self.goal[sid])))
            assert sw.txPacket() == OK
            self.periods += 1
            out = self.read()
        return out

    def standing(self) -> None:
        """Goals at the start pose and torque on everywhere (once), so a test can run alone."""
        if not self.goal:
            q0 = start_pose(DESC, load_testbed("flat")).q
            self.goal = {j.servo_id: round(_counts(j.servo_id, q0[i][k]))
                         for i, leg in enumerate(DESC.legs)
                         for k, j in enumerate(leg.joints)}  # fmt: skip
        if not self.torque:
            for sid in IDS:
                assert self.client.write(sid, 64, 1, 1) == (OK, 0)
            self.torque = True

    def tick(self) -> int:
        value, res, _ = self.client.read(11, 120, 2)
        assert res == OK
        return value


FAULTS = ["id=61:load=500", "id=62:freeze", "id=23:hw=overload@t=1.5"]


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory):
    truth = tmp_path_factory.mktemp("physics") / "truth.json"
    args = ["--physics", "pybullet", "--testbed", "flat", "--truth-out", str(truth)]
    args += [a for spec in FAULTS for a in ("--fault", spec)]
    proc, path = start_emulator(*args)
    r = Rig(proc, path, truth)
    yield r
    r.client.port.closePort()
    stop_emulator(proc)


def _counts(sid: int, q: float) -> float:
    j = JOINT[sid]
    return j.zero + j.direction * q * COUNTS_PER_RAD


def test_the_robot_stands_at_the_walks_start_pose(rig):
    present = rig.read()
    q0 = start_pose(DESC, load_testbed("flat")).q
    want = {j.servo_id: _counts(j.servo_id, q0[i][k]) for i, leg in enumerate(DESC.legs)
            for k, j in enumerate(leg.joints)}  # fmt: skip
    err = {s: abs(present[s][0] - want[s]) for s in IDS}
    assert max(err.values()) <= 4, err
    assert rig.tick() == 0  # nothing moves before the first goal write
    assert all(present[s][2] == 0 for s in IDS)  # torque off: no current yet
    rig.goal = {s: round(want[s]) for s in IDS}


def test_each_goal_write_is_one_control_period(rig):
    rig.standing()
    t0 = rig.tick()
    rig.cycle(24)
    assert rig.tick() - t0 == round(24 * PERIOD * 1000)  # simulated ms: 24 x 5/240 s = 500 ms
    sw = dxl.GroupSyncWrite(rig.client.port, rig.client.ph, 65, 1)  # LED: no period
    for sid in IDS:
        sw.addParam(sid, [1])
    assert sw.txPacket() == OK
    assert rig.client.write(11, 116, 4, rig.goal[11]) == (OK, 0)  # unicast goal: no period
    assert rig.tick() - t0 == round(24 * PERIOD * 1000)


def test_standing_currents_carry_the_body(rig):
    rig.standing()
    present = rig.cycle(12)
    gravity = np.array([0.0, 0.0, -DESC.gravity])
    loads = []
    for leg in DESC.legs:
        q = np.array([j.direction * (present[j.servo_id][0] - j.zero) for j in leg.joints])
        amps = [j.direction * present[j.servo_id][2] * CURRENT_UNIT_MA / 1000 for j in leg.joints]
        tau = np.array(amps) * np.array([j.kt for j in leg.joints])
        force = LegKinematics(leg).foot_force(q / COUNTS_PER_RAD, tau, gravity_body=gravity)
        loads.append(-force[2])
    # every foot carries some of the 93 N, and together they carry it (the body is level)
    assert min(loads) > 5.0, loads
    assert sum(loads) == pytest.approx(DESC.weight, rel=0.1), loads
    # the femurs hold the body up: the mirrored right servo (direction -1) reads the opposite
    # sign, and the torque is a good part of a newton-metre, well under the stall torque
    fl, fr = present[13][2], present[43][2]
    assert fl * fr < 0
    for sid in (13, 43):
        tau = abs(present[sid][2]) * CURRENT_UNIT_MA / 1000 * JOINT[sid].kt
        assert 0.3 < tau < JOINT[sid].effort / 2, (sid, tau)


def test_a_joint_follows_its_goal(rig):
    rig.standing()
    start = rig.read()[11][0]
    rig.goal[11] = start + 100  # FL coxa, 8.8 degrees
    first = rig.cycle(1)[11]
    assert first[0] > start + 20 and first[1] > 0  # moving towards the goal, positive speed
    later = rig.cycle(6)[11]
    assert abs(later[0] - (start + 100)) <= 5 and abs(later[1]) < 20
    rig.goal[11] = start
    rig.cycle(6)


def test_faults_in_physics_mode(rig):
    rig.standing()
    present = rig.read()
    assert present[61][2] == round(500 / CURRENT_UNIT_MA)  # load=MA overrides the current
    held = present[62][0]
    rig.goal[62] = held + 200
    assert rig.cycle(4)[62][0] == held  # frozen: neither the joint nor its reading moves
    rig.goal[62] = held
    # ML femur: shutdown at 1.5 s of simulated time (its torque goes, and its current)
    assert rig.tick() < 1500
    before = rig.read()[23]
    assert before[2] != 0 and rig.client.read(23, 64, 1)[0] == 1
    while rig.tick() < 1600:
        after = rig.cycle(1)[23]
    model, res, err = rig.client.ph.ping(rig.client.port, 23)
    assert (model, res) == (321, OK) and err & p.ERR_ALERT
    assert rig.client.read(23, 64, 1)[0] == 0 and after[2] == 0


def test_truth_is_written_on_sigterm(rig):
    rig.standing()
    rig.cycle(2)
    rig.client.port.closePort()
    assert stop_emulator(rig.proc) == 0
    truth = json.loads(rig.truth.read_text(encoding="utf-8"))
    assert truth["fell"] is None and truth["collapses"] == []
    assert truth["periods"] == rig.periods
    assert truth["sim_time"] == pytest.approx(rig.periods * PERIOD)
    body, start = truth["body"], truth["start_body"]
    assert math.hypot(body["x"] - start["x"], body["y"] - start["y"]) < 0.02
    assert 0.10 < body["z"] < 0.15


def test_exit_on_close_writes_truth(tmp_path: Path):
    truth = tmp_path / "truth.json"
    args = ["--physics", "pybullet", "--testbed", "flat", "--exit-on-close"]
    proc, path = start_emulator(*args, "--truth-out", str(truth))
    try:
        r = Rig(proc, path, truth)
        r.goal = {s: v[0] for s, v in r.read().items()}
        r.cycle(30)  # every torque off: 0.6 s of a limp robot
        r.client.port.closePort()
        assert proc.wait(10) == 0
    finally:
        stop_emulator(proc)
    record = json.loads(truth.read_text(encoding="utf-8"))
    assert record["periods"] == 30 and record["sim_time"] == pytest.approx(30 * PERIOD)
    assert record["fell"] and record["body"]["z"] < 0.08  # limp joints: the body sinks
    assert not list(tmp_path.glob(".truth.json.*"))  # no temporary file left behind


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--truth-out", "x.json"], "--truth-out needs --physics"),
        (["--physics", "pybullet", "--load", "50"], "--load has no meaning with --physics"),
    ],
)
def test_physics_options_are_checked(args: list[str], message: str):
    proc = subprocess.run(
        [sys.executable, "-m", "bt_probe", "emulate", *args],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode == 2 and proc.stdout == "" and message in proc.stderr

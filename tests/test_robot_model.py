"""Robot description loading: the shipped robots load, and every mistake names file and key."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from bt_probe.errors import ConfigError
from bt_probe.model.robot_description import (
    GaitSpec,
    JointSpec,
    LegSpec,
    RobotDescription,
    load_robot,
)

DATA = Path(__file__).parent / "data" / "robots"
SHIPPED = ("hexapod", "hexapod3")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_robot_loads(name: str) -> None:
    robot = load_robot(name)
    assert robot.name == name
    assert robot.leg_names == ("FL", "ML", "BL", "FR", "MR", "BR")
    assert robot.source.name == f"{name}.toml"
    links = sum(j.mass for leg in robot.legs for j in leg.joints)
    assert robot.body.mass + links == pytest.approx(robot.mass, abs=1e-6)
    assert robot.weight == pytest.approx(robot.mass * robot.gravity)
    assert robot.gait.probe_legs == ("FL", "FR")
    assert all(leg.probe == (leg.name in ("FL", "FR")) for leg in robot.legs)
    ids = [j.servo_id for leg in robot.legs for j in leg.joints]
    assert len(ids) == len(set(ids))
    for leg in robot.legs:
        assert isinstance(leg.joints, tuple)
        assert isinstance(leg.hip, tuple) and len(leg.hip) == 3
        assert leg.reach <= sum(j.link for j in leg.joints)
        assert (leg.track_y > 0) == (leg.name[1] == "L")
        for j in leg.joints:
            assert j.lower <= j.rest <= j.upper


def test_paper_hexapod_numbers() -> None:
    """The default robot carries the paper's facts (DESIGN.md section 3)."""
    robot = load_robot("hexapod")
    assert robot.mass == pytest.approx(9.51)
    assert (robot.body.length, robot.body.width) == pytest.approx((0.50, 0.28))
    assert robot.gait.forward_sequence == ("BR", "MR", "FR", "BL", "ML", "FL")
    assert robot.gait.backward_sequence == ("FR", "MR", "BR", "FL", "ML", "BL")
    assert robot.gait.stride("forward") == pytest.approx(0.30)
    assert robot.gait.stride("backward") == pytest.approx(0.25)
    assert robot.stance.body_height == pytest.approx(0.14)
    for leg in robot.legs:
        assert [j.axis for j in leg.joints] == ["yaw", "roll", "pitch", "pitch", "pitch"]
        assert [j.link for j in leg.joints] == pytest.approx([0.0665, 0.062, 0.1065, 0.088, 0.135])
        assert all(j.effort == pytest.approx(8.4) for j in leg.joints)
    assert robot.leg("FL").hip == pytest.approx((0.175, 0.09, 0.0))
    assert robot.leg("MR").hip == pytest.approx((0.0, -0.14, 0.0))
    assert robot.leg("BL").hip == pytest.approx((-0.175, 0.09, 0.0))


def test_hexapod3_has_three_joints_per_leg() -> None:
    robot = load_robot("hexapod3")
    assert all(leg.n_joints == 3 for leg in robot.legs)
    assert [j.axis for j in robot.legs[0].joints] == ["yaw", "pitch", "pitch"]


def test_accessors() -> None:
    robot = load_robot("hexapod")
    assert robot.leg_index("BR") == 5
    assert robot.leg("MR") is robot.legs[4]
    assert robot.legs[0].n_joints == 5
    assert robot.gait.sequence("forward") == robot.gait.forward_sequence
    assert robot.gait.sequence("backward") == robot.gait.backward_sequence
    with pytest.raises(KeyError, match="XX"):
        robot.leg("XX")
    with pytest.raises(ValueError, match="sideways"):
        robot.gait.sequence("sideways")
    with pytest.raises(ValueError, match="sideways"):
        robot.gait.stride("sideways")


def test_dataclasses_are_frozen() -> None:
    robot = load_robot("hexapod")
    for obj in (robot, robot.legs[0], robot.legs[0].joints[0], robot.gait, robot.motion):
        assert dataclasses.is_dataclass(obj)
        field = dataclasses.fields(obj)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, field, None)
    assert isinstance(robot, RobotDescription)
    assert isinstance(robot.legs[0], LegSpec)
    assert isinstance(robot.legs[0].joints[0], JointSpec)
    assert isinstance(robot.gait, GaitSpec)


def test_load_by_path_and_defaults() -> None:
    robot = load_robot(DATA / "minimal.toml")
    assert robot.name == "minimal"
    assert robot.source == DATA / "minimal.toml"
    # Defaults: probe_legs from the legs' probe flags, calibration and servo zero.
    assert robot.gait.probe_legs == ("A", "B")
    j = robot.legs[0].joints[0]
    assert (j.offset, j.zero, j.kt, j.torque_gain, j.torque_offset) == (0.0, 2048, 1.6, 1.0, 0.0)
    assert robot.legs[1].joints[1].direction == -1
    # no spot speed: a region-aware probe pushes every spot at the probe speed
    assert robot.motion.spot_speed is None
    assert robot.motion.spot_push_speed == robot.motion.probe_speed
    assert load_robot("hexapod").motion.spot_speed is None  # shipped: spots at probe_speed
    # the servos' force noise: none unless the file says (the hexapod: 1.5 N)
    assert robot.force_noise == 0.0
    assert load_robot("hexapod").force_noise == pytest.approx(1.5)
    # a stepping foot swings up at once, as shipped (unloading it first is the robot's choice)
    assert robot.motion.unload_before_swing is False
    assert load_robot("hexapod").motion.unload_before_swing is False


def test_unknown_robot_name() -> None:
    with pytest.raises(ConfigError, match="no shipped robot"):
        load_robot("no-such-robot")


# (file, dotted key expected in the message, a fragment of the message)
BROKEN = [
    ("missing_key", "leg[1].joint[1].upper", "missing required key"),
    ("missing_table", "stance", "missing required table"),
    ("wrong_type", "body.length", "expected a number"),
    ("wrong_type_bool", "leg[0].probe", "expected true or false"),
    ("unknown_key", "motion.body_sped", "unknown key"),
    ("unknown_joint_key", "leg[2].joint[0].lenght", "unknown key"),
    ("unknown_top_key", "colour", "unknown key"),
    ("lower_above_upper", "leg[2].joint[1].lower", "must be <= upper"),
    ("rest_outside", "leg[0].joint[1].rest", "within [lower, upper]"),
    ("duplicate_leg", "leg[1].name", "duplicate leg name"),
    ("duplicate_joint", "leg[0].joint[1].name", "duplicate joint name"),
    ("duplicate_servo", "leg[2].joint[0].servo_id", "already used"),
    ("servo_id_range", "leg[2].joint[1].servo_id", "must be <= 252"),
    ("direction", "leg[1].joint[1].direction", "must be 1 or -1"),
    ("sequence_not_permutation", "gait.forward_sequence", "permutation"),
    ("sequence_unknown_leg", "gait.backward_sequence", "permutation"),
    ("sequence_short", "gait.forward_sequence", "permutation"),
    ("probe_legs", "gait.probe_legs", "unknown leg 'X'"),
    ("zero_link", "leg[0].joint[0].link", "must be > 0"),
    ("negative_mass", "leg[1].joint[0].mass", "must be > 0"),
    ("zero_width", "body.width", "must be > 0"),
    ("spot_speed", "motion.spot_speed", "must be > 0"),
    ("unload_before_swing", "motion.unload_before_swing", "expected true or false"),
    ("force_noise", "control.force_noise", "must be >= 0"),
    ("mass_mismatch", "mass", "must equal body.mass + all link masses"),
    ("bad_axis", "leg[0].joint[0].axis", "must be one of yaw, roll, pitch"),
    ("bad_stance", "gait.stance", "must be one of"),
    ("reach", "leg[0].reach", "sum of link lengths"),
    ("hip_vector", "leg[0].hip", "array of 3"),
    ("too_few_legs", "leg", "at least 3 legs"),
]


@pytest.mark.parametrize(("stem", "key", "fragment"), BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_file_names_file_and_key(stem: str, key: str, fragment: str) -> None:
    path = DATA / f"broken_{stem}.toml"
    with pytest.raises(ConfigError) as info:
        load_robot(path)
    err = info.value
    message = str(err)
    assert path.name in message
    assert f": {key}: " in message, message
    assert err.key == key
    assert fragment in message
    assert "\n" not in message


def test_broken_syntax_names_file() -> None:
    path = DATA / "broken_syntax.toml"
    with pytest.raises(ConfigError, match="invalid TOML") as info:
        load_robot(path)
    assert path.name in str(info.value)


def test_every_broken_file_is_covered() -> None:
    """Each broken_*.toml in the data folder has a case above (and vice versa)."""
    stems = {p.stem.removeprefix("broken_") for p in DATA.glob("broken_*.toml")}
    assert stems == {b[0] for b in BROKEN} | {"syntax"}


def test_minimal_base_is_valid() -> None:
    """The broken files are the minimal robot plus one mistake, so the base must load."""
    assert load_robot(DATA / "minimal.toml").leg_names == ("A", "B", "C")


def test_the_force_noise_holds_where_the_backend_does_not_sense_exactly() -> None:
    """The simulators' torques carry no sensing noise (`exact_forces`): their pushes are
    judged as exact whatever the robot file says; any other backend (the servos, a plugin)
    has the file's `control.force_noise`."""
    from bt_probe.backends.kinematic import KinematicBackend
    from bt_probe.backends.pybullet_sim import PyBulletBackend
    from bt_probe.backends.servo import ServoBackend
    from bt_probe.robot.facade import Robot

    desc = load_robot("hexapod")
    assert desc.force_noise == pytest.approx(1.5)
    assert KinematicBackend.exact_forces and PyBulletBackend.exact_forces
    assert not getattr(ServoBackend, "exact_forces", False)

    class Plugin:  # a backend that says nothing about its sensing
        link_weights = False

    from bt_probe.model.testbed import load_testbed

    assert Robot(desc, KinematicBackend(load_testbed("flat"))).force_noise == 0.0
    assert Robot(desc, Plugin()).force_noise == pytest.approx(1.5)  # type: ignore[arg-type]

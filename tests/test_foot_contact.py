"""The foot is a sphere, not a point: what it stands on at a patch's edge, on both backends.

The kinematic robot's contact kernel is checked case by case (`kinematic_contact.ground`);
then one push at a tile's edge, on the kinematic robot and in PyBullet alike, must end the
same way on both: a foot 1-3 mm inside the tile shares the push with the panel's corner,
breaks the tile and stays on the corner; one 6 mm or more inside breaks it and goes through;
one 2 cm short of it leaves it whole.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from tile_rig import FR, FR_X, FR_Y, push_down, stand, tile_testbed

from bt_probe.backends import kinematic_contact as contact
from bt_probe.model.foot_contact import EDGE_CATCH, edge_drop
from bt_probe.model.robot_description import RobotDescription, load_robot
from bt_probe.model.urdf import FOOT_RADIUS

LEG_K = 1.0e4


def test_edge_drop() -> None:
    assert edge_drop(0.0) == 0.0
    assert edge_drop(0.005) == pytest.approx(0.015 - math.sqrt(0.015**2 - 0.005**2))
    assert edge_drop(-0.005) == edge_drop(0.005)
    assert edge_drop(0.03) == FOOT_RADIUS  # out of reach
    assert 0.0 < EDGE_CATCH < FOOT_RADIUS


def _ground(feet: np.ndarray, collapsed: bool, strength_k: float = 5.0e3) -> dict[str, object]:
    """`ground` for feet (n x 3) by one patch x in [0.60, 0.70], y in [-0.1, 0.1]."""
    n = len(feet)
    bounds = np.array([[0.60, -0.1, 0.70, 0.1]])
    out = {
        "region": np.empty(n, dtype=np.int64),
        "solid": np.empty(n, dtype=bool),
        "k": np.empty(n),
        "offset": np.empty(n),
        "edge_region": np.empty(n, dtype=np.int64),
        "edge": np.empty((n, 2)),
        "mode": np.empty(n, dtype=np.int64),
    }
    contact.ground(
        np.ascontiguousarray(feet, dtype=float), bounds, np.array([collapsed]),
        np.array([strength_k]), 2.0e5, 1.5, 0.5, LEG_K, FOOT_RADIUS, EDGE_CATCH,
        -np.asarray(feet, dtype=float)[:, 2], *out.values(),
    )  # fmt: skip
    return out


def series(*ks: float) -> float:
    return 1.0 / sum(1.0 / k for k in ks)


def test_over_a_hole_the_edge_catches_within_the_catch_distance() -> None:
    feet = np.array(
        [
            [0.603, 0.0, -0.004],  # 3 mm inside the collapsed patch: on the panel's corner
            [0.606, 0.0, -0.004],  # 6 mm inside: slides in
            [0.65, 0.0, -0.004],  # the middle: nothing
            [0.595, 0.0, -0.004],  # on the panel 5 mm short of it: the panel, as ever
            [1.503, 0.3, -0.004],  # 3 mm past the platform's end: on its corner
            [1.52, 0.3, -0.004],  # 2 cm past: nothing
        ]
    )
    g = _ground(feet, collapsed=True)
    assert g["solid"].tolist() == [True, False, False, True, True, False]
    assert g["mode"].tolist() == [contact.EDGE, 0, 0, contact.CENTRE, contact.EDGE, 0]
    assert g["region"].tolist() == [0, 0, 0, -1, -1, -1]
    # resting on the corner, the foot is that much less squeezed, on the panel's stiffness
    assert g["offset"][0] == pytest.approx(edge_drop(0.003))
    assert g["k"][0] == pytest.approx(series(LEG_K, 2.0e5))
    assert g["offset"][4] == pytest.approx(edge_drop(0.003))
    assert g["offset"][3] == 0.0 and g["edge_region"][3] == -1  # a broken patch bears nothing


def test_on_a_soft_patch_by_its_edge_patch_and_panel_share_the_load() -> None:
    # 3 mm inside an intact styrofoam patch, squeezed 4 mm: two contacts in parallel, each
    # the leg in series with its ground (as PyBullet combines them)
    g = _ground(np.array([[0.603, 0.0, -0.004]]), collapsed=False)
    h, kc, ks = edge_drop(0.003), series(LEG_K, 5.0e3), series(LEG_K, 2.0e5)
    assert g["mode"][0] == contact.BOTH and g["edge_region"][0] == -1
    assert g["k"][0] == pytest.approx(kc + ks)
    assert g["offset"][0] == pytest.approx(ks * h / (kc + ks))
    centre, edge = np.empty(1), np.empty(1)
    contact.region_loads(
        np.array([44.0]), np.array([5.0e3]), 2.0e5, LEG_K, g["region"], g["edge"], g["mode"],
        centre, edge,
    )  # fmt: skip
    assert centre[0] + edge[0] == pytest.approx(44.0)
    assert centre[0] == pytest.approx(kc * (44.0 + ks * h) / (kc + ks))
    assert 10.0 < centre[0] < 13.0  # a 44 N push just breaks a 12 N styrofoam tile here
    # barely pressed, the sphere has not sunk to the panel's corner: the patch alone
    light = _ground(np.array([[0.603, 0.0, -0.0001]]), collapsed=False)
    assert light["mode"][0] == contact.CENTRE and light["k"][0] == pytest.approx(kc)
    # on the panel 3 mm short of a patch, the foot reaches the patch too
    beside = _ground(np.array([[0.597, 0.0, -0.004]]), collapsed=False)
    assert beside["mode"][0] == contact.BOTH and beside["edge_region"][0] == 0


# -- one push at a tile's edge, on both backends ---------------------------------------------------


@pytest.fixture(scope="module")
def desc() -> RobotDescription:
    return load_robot("hexapod")


def pushed(desc: RobotDescription, tmp_path: Path, backend: str, inside: float) -> tuple:
    """Push FR 3 cm down for 2.5 s with its centre `inside` the tile: (collapses, the foot's
    true load at the end, the fall)."""
    # the tile's near edge `inside` behind the foot; 8 N, well inside a push's share there
    robot = stand(desc, tile_testbed(tmp_path, x=FR_X - inside + 0.04, strength=8.0), backend)
    try:
        assert robot.feet[FR, :2] == pytest.approx([FR_X, FR_Y], abs=1e-6)
        push = push_down(robot, FR, depth=0.03)
        while robot.time < 2.5:
            next(push)
        truth = robot.backend.truth()
        assert truth.foot_loads is not None
        return len(truth.collapses), float(truth.foot_loads[FR]), truth.fell
    finally:
        robot.backend.close()


@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
@pytest.mark.parametrize("inside", [0.001, 0.003])
def test_a_push_by_a_tiles_edge_breaks_it_and_rests_on_the_panel(desc, tmp_path, backend, inside):
    """1-3 mm inside the tile: the push loads tile and panel together, the tile breaks, and
    the foot stays on the panel's corner."""
    collapses, load, fell = pushed(desc, tmp_path, backend, inside)
    assert collapses == 1
    assert load > 20.0  # the panel's corner carries the push on
    assert fell is None


@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
def test_a_push_beside_a_tile_leaves_it_whole(desc, tmp_path, backend) -> None:
    """The foot on the panel 2 cm short of the tile, beyond the sphere's reach: the tile is
    not loaded at all."""
    collapses, load, fell = pushed(desc, tmp_path, backend, inside=-0.02)
    assert collapses == 0 and load > 20.0 and fell is None


@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
@pytest.mark.parametrize("inside", [0.006, 0.012])
def test_a_push_inside_a_tile_breaks_it_and_goes_through(desc, tmp_path, backend, inside):
    """6 and 12 mm inside: the tile breaks and the sphere, beyond the catch distance of the
    panel's corner, slides into the hole."""
    collapses, load, fell = pushed(desc, tmp_path, backend, inside)
    assert collapses == 1
    assert load == pytest.approx(0.0, abs=1.0)
    assert fell is None  # a probe through a tile is not a fall

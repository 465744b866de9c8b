"""Testbed and materials files: loading, geometry queries, and one-line errors for bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bt_probe.errors import ConfigError
from bt_probe.files import resources
from bt_probe.files.toml_check import Table
from bt_probe.model import testbed as tb_mod
from bt_probe.model.materials import Material, default_materials_path, load_materials
from bt_probe.model.testbed import load_testbed, parse_testbed

BROKEN = Path(__file__).parent / "data" / "testbeds"
SHIPPED = ["double-collapse", "experiment-a", "flat"]
MATERIALS = load_materials()


def _tb(name: str) -> tb_mod.Testbed:
    return load_testbed(name)


# --- materials ----------------------------------------------------------------------------


def test_shipped_materials_load_with_the_required_names():
    assert default_materials_path().is_file()
    required = {"wood", "styrofoam", "balsa", "peat", "thin_ice", "hard_ice", "sand", "gravel"}
    assert required <= set(MATERIALS)
    for name, m in MATERIALS.items():
        assert isinstance(m, Material)
        assert m.name == name
        assert m.stiffness > 0 and m.damping >= 0 and m.friction >= 0
        assert m.description


def test_material_strengths_fit_the_robot():
    """Collapsible: above 0, below the weakest probe push (~40 N). Others: infinite."""
    for m in MATERIALS.values():
        if m.collapsible:
            assert 0.0 < m.strength < 40.0, m.name
        else:
            assert m.strength == math.inf, m.name
    # A foot that stands on foam or balsa carries 15-30 N: either must give way under it.
    assert 5.0 <= MATERIALS["styrofoam"].strength <= 15.0
    assert 5.0 <= MATERIALS["balsa"].strength <= 15.0
    assert MATERIALS["thin_ice"].collapsible and MATERIALS["peat"].collapsible
    assert not MATERIALS["hard_ice"].collapsible
    assert not MATERIALS["sand"].collapsible and not MATERIALS["gravel"].collapsible


def test_material_stiffness_ordering():
    wood = MATERIALS["wood"].stiffness
    assert MATERIALS["sand"].stiffness < wood and MATERIALS["gravel"].stiffness < wood
    assert MATERIALS["peat"].stiffness < MATERIALS["styrofoam"].stiffness
    # thin ice is "stiff then collapses": an order of magnitude stiffer than the foam sheet
    assert MATERIALS["thin_ice"].stiffness >= 10 * MATERIALS["styrofoam"].stiffness


def test_material_is_frozen():
    with pytest.raises(AttributeError):
        MATERIALS["wood"].stiffness = 1.0  # type: ignore[misc]


_GOOD_MATERIAL = """
[material.foam]
stiffness = 5000.0
damping = 30.0
collapsible = true
strength = 25.0
friction = 0.5
description = "foam"
"""


@pytest.mark.parametrize(
    ("text", "key", "fragment"),
    [
        (_GOOD_MATERIAL.replace("strength = 25.0\n", ""), "material.foam.strength", "missing"),
        (_GOOD_MATERIAL.replace("25.0", "0"), "material.foam.strength", "must be > 0"),
        (
            _GOOD_MATERIAL.replace("collapsible = true", "collapsible = false"),
            "material.foam.strength",
            "only a collapsible material",
        ),
        (
            _GOOD_MATERIAL.replace("stiffness = 5000.0", "stiffness = 0"),
            "material.foam.stiffness",
            "must be > 0",
        ),
        (
            _GOOD_MATERIAL.replace("damping = 30.0", "damping = -1"),
            "material.foam.damping",
            "must be >= 0",
        ),
        (
            _GOOD_MATERIAL.replace("collapsible = true", "collapsible = 1"),
            "material.foam.collapsible",
            "expected true or false",
        ),
        (_GOOD_MATERIAL + "colour = 'white'\n", "material.foam.colour", "unknown key"),
        (
            _GOOD_MATERIAL.replace("[material.foam]", "[material.'2foam']"),
            "material.2foam",
            "a material name",
        ),
        ("version = 1\n" + _GOOD_MATERIAL, "version", "unknown key"),
        ("[material]\n", "material", "no materials"),
        ("", "material", "missing required table"),
    ],
)
def test_bad_materials_file_names_file_and_key(tmp_path, text, key, fragment):
    path = tmp_path / "mats.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_materials(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: {key}: "), msg
    assert fragment in msg
    assert "\n" not in msg


def test_good_custom_materials_file(tmp_path):
    path = tmp_path / "mats.toml"
    path.write_text(_GOOD_MATERIAL)
    mats = load_materials(path)
    assert list(mats) == ["foam"]
    assert mats["foam"] == Material("foam", 5000.0, 30.0, 25.0, True, 0.5, "foam")


# --- shipped testbeds ---------------------------------------------------------------------


def test_every_shipped_testbed_is_listed_and_loads():
    assert resources.shipped_names("testbeds") == SHIPPED
    for name in SHIPPED:
        tb = load_testbed(name)
        assert tb.name == name
        assert (tb.length, tb.width, tb.panel_width, tb.height) == (1.5, 1.0, 0.09, 0.3)
        assert tb.start == (0.42, 0.0, 0.0)
        assert tb.goal_x == 0.95
        assert tb.surface.name == "wood"
        assert tb.source == resources.data_dir("testbeds") / f"{name}.toml"
        assert [r.index for r in tb.regions] == list(range(len(tb.regions)))


def test_flat_has_no_regions():
    tb = _tb("flat")
    assert tb.regions == ()
    assert tb.region_bounds.shape == (0, 4)
    pts = np.array([[0.5, 0.0], [2.0, 0.0]])
    assert tb.region_index(pts).tolist() == [-1, -1]
    assert tb.material_at(pts[0]) is tb.surface


def test_experiment_a_regions():
    tb = _tb("experiment-a")
    got = [(r.x, r.y, r.size_x, r.size_y, r.material.name, r.strength) for r in tb.regions]
    assert got == [
        (0.945, -0.30, 0.09, 0.16, "styrofoam", 12.0),
        (0.995, 0.30, 0.09, 0.16, "styrofoam", 12.0),
        (1.195, 0.30, 0.09, 0.16, "styrofoam", 12.0),
    ]
    assert all(r.collapsible for r in tb.regions)


def test_double_collapse_alternative_is_ten_cm_behind_and_separate():
    tb = _tb("double-collapse")
    primary, alternative = tb.regions
    assert primary.x - alternative.x == pytest.approx(0.10)
    assert primary.y == alternative.y == -0.30
    assert (primary.size_x, primary.size_y) == (0.08, 0.16)
    assert alternative.bounds[2] < primary.bounds[0]  # a strip of wood between them
    assert tb.region_index([primary.x, primary.y]) == 0
    assert tb.region_index([alternative.x, alternative.y]) == 1
    assert tb.region_index([0.895, -0.30]) == -1


def test_shipped_name_and_explicit_path_load_the_same():
    by_name = load_testbed("experiment-a")
    path = resources.data_dir("testbeds") / "experiment-a.toml"
    assert load_testbed(path) == by_name
    assert load_testbed(str(path)) == by_name


def test_missing_file_is_one_line_naming_it():
    with pytest.raises(ConfigError) as exc:
        load_testbed("no/such/testbed.toml")
    msg = str(exc.value)
    assert "no/such/testbed.toml" in msg and "no such file" in msg
    assert "\n" not in msg
    with pytest.raises(ConfigError) as exc:
        load_testbed("nonexistent")
    assert "nonexistent" in str(exc.value) and "experiment-a" in str(exc.value)


def test_custom_materials_argument_is_used():
    soft_wood = Material("wood", 1.0, 0.0, math.inf, False, 0.3, "test wood")
    tb = load_testbed("flat", materials={"wood": soft_wood})
    assert tb.surface is soft_wood
    with pytest.raises(
        ConfigError,
        match=r"region\[0\]\.material: unknown material 'styrofoam' "
        r"\(known: wood\)",
    ):
        load_testbed("experiment-a", materials={"wood": soft_wood})


# --- geometry on hand-computed points ---------------------------------------------------


EPS = 1e-6


def test_region_index_hand_computed_points():
    tb = _tb("experiment-a")
    r0 = tb.regions[0]  # x [0.90, 0.99], y [-0.38, -0.22]
    assert r0.bounds == pytest.approx((0.90, -0.38, 0.99, -0.22))
    pts = np.array(
        [
            [0.945, -0.30],  # centre
            [0.90 + EPS, -0.38 + EPS],  # low corner, just in
            [0.99 - EPS, -0.22 - EPS],  # high corner, just in
            [0.90 - EPS, -0.30],  # just behind
            [0.99 + EPS, -0.30],  # just ahead
            [0.945, -0.38 - EPS],  # just right
            [0.945, -0.22 + EPS],  # just left
            [0.99 + EPS, -0.22 + EPS],  # diagonally out past the high corner
            [0.995, 0.30],  # centre of region 1
            [1.195, 0.30],  # centre of region 2
            [0.5, 0.0],  # plain wood
            [2.0, 0.0],  # off the platform
        ]
    )
    assert tb.region_index(pts).tolist() == [0, 0, 0, -1, -1, -1, -1, -1, 1, 2, -1, -1]
    assert r0.contains(pts).tolist() == [True, True, True] + [False] * 9


def test_region_owns_its_low_edges_only():
    tb = _tb("experiment-a")
    x0, y0, x1, y1 = tb.regions[0].bounds
    assert tb.region_index([[x0, y0], [x0, -0.3], [x1, -0.3], [0.945, y1]]).tolist() == [
        0,
        0,
        -1,
        -1,
    ]


def test_on_platform_hand_computed_points():
    tb = _tb("flat")
    pts = np.array(
        [
            [0.75, 0.0],  # centre
            [0.0, 0.0],  # start edge, included
            [1.5, 0.5],  # far left corner, included
            [0.0, -0.5],  # near right corner, included
            [-EPS, 0.0],  # behind the start edge
            [1.5 + EPS, 0.0],  # past the far edge
            [0.75, 0.5 + EPS],  # off the left side
            [0.75, -0.5 - EPS],  # off the right side
            [-1.0, 3.0],  # far away
        ]
    )
    assert tb.on_platform(pts).tolist() == [True] * 4 + [False] * 5


def test_queries_broadcast_over_any_leading_shape():
    tb = _tb("experiment-a")
    grid = np.stack(np.meshgrid(np.linspace(-0.2, 1.7, 7), np.linspace(-0.6, 0.6, 5)), axis=-1)
    assert grid.shape == (5, 7, 2)
    assert tb.region_index(grid).shape == (5, 7)
    assert tb.on_platform(grid).shape == (5, 7)
    assert tb.regions[0].contains(grid).shape == (5, 7)
    assert tb.region_index([0.945, -0.3]).shape == ()
    assert tb.region_index(np.zeros((0, 2))).shape == (0,)
    with pytest.raises(ValueError, match="shape"):
        tb.region_index([1.0, 2.0, 3.0])


def test_material_and_strength_at():
    tb = _tb("experiment-a")
    assert tb.material_at([0.945, -0.30]).name == "styrofoam"
    assert tb.material_at((0.5, 0.0)).name == "wood"
    assert tb.material_at(np.array([1.6, 0.0])) is None
    assert tb.material_at([0.5, -0.51]) is None
    s = tb.strength_at([[0.945, -0.30], [0.5, 0.0], [1.6, 0.0]])
    assert s.tolist() == [12.0, math.inf, 0.0]
    with pytest.raises(ValueError):
        tb.material_at([[0.5, 0.0], [0.6, 0.0]])


def test_panel_edges():
    edges = _tb("flat").panel_edges()
    assert len(edges) == 16  # 150 cm / 9 cm = 16 full panels and a 6 cm one
    assert np.allclose(edges, 0.09 * np.arange(1, 17))
    assert np.all((edges > 0) & (edges < 1.5))
    # a length that is a whole number of panels has no joint at the far edge
    tb = parse_testbed(_table(_doc(length=0.9, goal_x=0.8)), MATERIALS)
    assert np.allclose(tb.panel_edges(), 0.09 * np.arange(1, 10))


def test_strength_n_overrides_the_material():
    doc = _doc(region=[_reg(0.5, 0.0, material="balsa", strength_n=12.5), _reg(1.0, 0.0)])
    tb = parse_testbed(_table(doc), MATERIALS)
    assert [r.strength for r in tb.regions] == [12.5, 12.0]
    assert [r.name for r in tb.regions] == ["region[0]", "region[1]"]


def test_non_collapsible_region_is_allowed_and_never_collapses():
    tb = parse_testbed(_table(_doc(region=[_reg(0.5, 0.0, material="sand")])), MATERIALS)
    assert tb.regions[0].strength == math.inf and not tb.regions[0].collapsible
    assert tb.material_at([0.5, 0.0]).name == "sand"


def test_abutting_regions_are_allowed():
    # exactly representable edges: x [0.8125, 0.9375) | [0.9375, 1.0625); y [-0.375, -0.125)
    sq = {"sx": 0.125, "sy": 0.25}
    doc = _doc(region=[_reg(0.875, -0.25, **sq), _reg(1.0, -0.25, **sq), _reg(0.875, 0.0, **sq)])
    tb = parse_testbed(_table(doc), MATERIALS)
    edges = [[0.9375, -0.25], [0.875, -0.125], [0.9375, -0.125], [1.0625, -0.25]]
    assert tb.region_index(edges).tolist() == [1, 2, -1, -1]
    # centre-computed edges that miss each other by a rounding error are still "abutting"
    doc = _doc(region=[_reg(0.945, -0.3), _reg(1.035, -0.3), _reg(0.945, -0.14)])
    assert len(parse_testbed(_table(doc), MATERIALS).regions) == 3


# --- broken files -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("stem", "key", "fragment"),
    [
        ("missing_goal", "goal_x", "missing required key"),
        ("missing_region_material", "region[0].material", "missing required key"),
        ("wrong_type_length", "length", "expected a number, got a string"),
        ("wrong_type_start", "start", "expected a table"),
        ("wrong_type_region_x", "region[0].x", "expected a number, got a boolean"),
        ("unknown_key_top", "lenght", "unknown key"),
        ("unknown_key_start", "start.z", "unknown key"),
        ("unknown_key_region", "region[1].colour", "unknown key"),
        ("unknown_material", "region[1].material", "unknown material 'foam' (known: balsa, "),
        ("unknown_surface", "surface", "unknown material 'concrete'"),
        ("collapsible_surface", "surface", "'styrofoam' collapses"),
        ("nonpositive_width", "width", "must be > 0"),
        ("nonpositive_panel", "panel_width", "must be > 0"),
        ("nonpositive_region_size", "region[0].size_y", "must be > 0"),
        ("region_off_platform", "region[0]", "off the platform"),
        ("region_off_far_edge", "region[0]", "off the platform"),
        ("overlapping_regions", "region[1]", "overlaps region[0]"),
        ("start_off_platform", "start", "off the platform"),
        ("goal_behind_start", "goal_x", "ahead of start.x"),
        ("goal_beyond_platform", "goal_x", "beyond the platform"),
        ("strength_zero", "region[0].strength_n", "must be > 0"),
        ("strength_negative", "region[0].strength_n", "must be > 0"),
        ("strength_on_rigid", "region[0].strength_n", "does not collapse"),
        ("duplicate_region_name", "region[1].name", "duplicate region name 'foam'"),
        ("invalid_toml", None, "invalid TOML"),
    ],
)
def test_broken_file_error_names_file_and_key(stem, key, fragment):
    path = BROKEN / f"{stem}.toml"
    with pytest.raises(ConfigError) as exc:
        load_testbed(path)
    msg = str(exc.value)
    where = f"{stem}.toml: {key}: " if key else f"{stem}.toml: "
    assert where in msg, msg
    assert fragment in msg, msg
    assert "\n" not in msg
    assert exc.value.key == key


def test_every_broken_file_is_covered():
    """A broken file nobody tests is dead weight; one that loads is no broken file."""
    for path in sorted(BROKEN.glob("*.toml")):
        with pytest.raises(ConfigError):
            load_testbed(path)


# --- properties ---------------------------------------------------------------------------


def _doc(**over) -> dict:
    doc = {
        "name": "generated",
        "length": 1.5,
        "width": 1.0,
        "panel_width": 0.09,
        "height": 0.3,
        "start": {"x": 0.42, "y": 0.0, "yaw": 0.0},
        "goal_x": 0.95,
    }
    doc.update(over)
    return doc


def _reg(x, y, sx=0.09, sy=0.16, material="styrofoam", **over) -> dict:
    return {"x": x, "y": y, "size_x": sx, "size_y": sy, "material": material, **over}


def _table(doc: dict) -> Table:
    return Table(doc, Path("generated.toml"), "")


def _overlap(a: shapely.Polygon, b: shapely.Polygon) -> bool:
    """More than an edge (or a rounding-error sliver) in common."""
    inter = a.intersection(b)
    if inter.is_empty:
        return False
    x0, y0, x1, y1 = inter.bounds
    return x1 - x0 > 1e-9 and y1 - y0 > 1e-9


coords = st.floats(-0.2, 1.7, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(SHIPPED), x=coords, y=st.floats(-0.7, 0.7, allow_nan=False))
def test_shipped_point_is_in_at_most_one_region(name, x, y):
    tb = _tb(name)
    p = np.array([x, y])
    inside = [bool(r.contains(p)) for r in tb.regions]
    assert sum(inside) <= 1
    i = int(tb.region_index(p))
    assert i == (inside.index(True) if any(inside) else -1)
    if i >= 0:
        assert tb.on_platform(p)
    m = tb.material_at(p)
    if not tb.on_platform(p):
        assert m is None
    else:
        assert m is (tb.regions[i].material if i >= 0 else tb.surface)


_fraction = st.floats(0.0, 1.0, exclude_max=True)


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(["experiment-a", "double-collapse"]), data=st.data())
def test_points_inside_a_region_map_to_it(name, data):
    tb = _tb(name)
    r = data.draw(st.sampled_from(tb.regions))
    u, v = data.draw(_fraction), data.draw(_fraction)
    x0, y0, x1, y1 = r.bounds
    p = np.array([x0 + u * (x1 - x0), y0 + v * (y1 - y0)])
    assume(p[0] < x1 and p[1] < y1)  # rounding could land on the (excluded) high edge
    assert tb.region_index(p) == r.index
    assert tb.region_index(p[None, :]).tolist() == [r.index]


regions_strategy = st.lists(
    st.tuples(
        st.floats(-0.1, 1.6),  # x
        st.floats(-0.6, 0.6),  # y
        st.floats(0.01, 0.4),  # size_x
        st.floats(0.01, 0.4),  # size_y
    ),
    max_size=6,
)


@settings(max_examples=300, deadline=None)
@given(regions=regions_strategy, points=st.lists(st.tuples(coords, coords), max_size=20))
def test_generated_testbeds_accept_exactly_the_disjoint_on_platform_layouts(regions, points):
    doc = _doc(region=[_reg(x, y, sx, sy) for x, y, sx, sy in regions])
    boxes = [
        shapely.box(x - sx / 2, y - sy / 2, x + sx / 2, y + sy / 2) for x, y, sx, sy in regions
    ]
    platform = shapely.box(0.0, -0.5, 1.5, 0.5).buffer(1e-9, join_style="mitre")
    try:
        tb = parse_testbed(_table(doc), MATERIALS)
    except ConfigError as exc:
        # the first bad region is named, and shapely agrees it is bad
        assert exc.key is not None and exc.key.startswith("region[")
        i = int(exc.key[len("region[") : exc.key.index("]")])
        if "off the platform" in exc.message:
            assert not platform.contains(boxes[i])
        else:
            assert "overlaps region[" in exc.message
            j = int(exc.message.split("overlaps region[")[1].split("]")[0])
            assert j < i
            assert _overlap(boxes[i], boxes[j])
        # ...and every region before it was fine
        for k in range(i):
            assert platform.contains(boxes[k])
            assert not any(_overlap(boxes[k], boxes[m]) for m in range(k))
        return
    assert len(tb.regions) == len(regions)
    for k, box in enumerate(boxes):
        assert platform.contains(box)
        assert not any(_overlap(box, boxes[m]) for m in range(k))
    if not points:
        return
    pts = np.array(points)
    # regions may abut with a rounding-error sliver between them: away from the edges, a point
    # is in at most one region
    clear = np.array(
        [all(b.exterior.distance(shapely.Point(p)) > 1e-8 for b in boxes) for p in pts]
    )
    counts = sum(r.contains(pts).astype(int) for r in tb.regions) if tb.regions else 0
    assert np.all(np.asarray(counts)[clear] <= 1) if tb.regions else True
    idx = tb.region_index(pts)
    for k, r in enumerate(tb.regions):
        assert np.array_equal(idx == k, r.contains(pts))
    assert np.all(tb.on_platform(pts[idx >= 0]))

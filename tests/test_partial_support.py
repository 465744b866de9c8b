"""Partial support in the collapse detector (issue 13): the give_way feature, edge probes in
the datasets, and models of either feature set."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from bt_probe.collapse import svm as cs
from bt_probe.collapse import training
from bt_probe.collapse.dataset import (
    EDGE_INSETS,
    PROBE_REGION_SIZE,
    DatasetError,
    read_dataset,
    sample_plan,
)
from bt_probe.collapse.features import (
    FALL_SETTLE,
    FEATURE_NAMES,
    PAPER_FEATURES,
    features,
    largest_fall,
)
from bt_probe.collapse.give_way import gave_way
from bt_probe.collapse.profile import ProbeProfile
from bt_probe.files.resources import data_dir

#: PyBullet, experiment B region I: a push 4 mm inside a balsa patch, which broke at 37.3 N
#: while the panel's corner held the foot (the give-way rule's own test case).
BALSA = [2.79, 8.45, 11.06, 13.26, 15.28, 17.38, 18.98, 20.96, 22.77, 24.53, 26.05, 27.93,
         29.67, 31.37, 33.07, 34.79, 37.33, 34.37, 36.35, 39.19, 40.67, 41.69, 42.72, 43.68,
         41.04, 41.29, 41.31, 41.2, 41.32, 41.29]  # fmt: skip
DT = 0.02


def _times(n: int) -> list[float]:
    return [DT * k for k in range(n)]


def test_largest_fall_is_the_dip_below_the_running_peak_while_pushing() -> None:
    hold = DT * BALSA.index(43.68)
    caught = largest_fall(_times(len(BALSA)), BALSA, hold)
    assert caught == pytest.approx((37.33 - 34.37) / 37.33)  # one sample: 8 %, then rising
    sound = [*BALSA[:16], 36.5, 38.2, 39.9, 41.6, 43.3, 43.68, 41.04, 41.29, 41.31, 41.2]
    assert largest_fall(_times(len(sound)), sound, DT * sound.index(43.68)) == 0.0
    # the sag once the foot stopped is not counted; without a hold time it is
    assert largest_fall(_times(len(sound)), sound, None) > 0.05
    # a whole collapse: the force falls to nothing while the foot is driven on
    gone = [1.0, 6.0, 11.0, 14.0, 12.0, 0.5, 0.1, 0.0, 0.0, 0.0]
    assert largest_fall(_times(len(gone)), gone, None) == pytest.approx(1.0, abs=0.02)


def test_largest_fall_ignores_the_landing_and_small_forces() -> None:
    # PyBullet, a foot landing at 5 cm/s: 12.7 N, then 12.01, 0.04 s after the touch
    bounce = [4.28, 12.7, 12.01, 14.5, 23.92, 29.12, 32.53, 35.06, 39.37, 44.14]
    assert 2 * DT < FALL_SETTLE
    assert largest_fall(_times(len(bounce)), bounce, None) == 0.0
    small = [0.5, 3.0, 9.0, 4.0, 9.5, 2.0, 8.0]  # never 10 N: a wobble, not a break
    assert largest_fall(_times(len(small)), small, None) == 0.0
    assert largest_fall([], [], None) == 0.0
    f = features([1.0, 5.0], [0.0, 0.001], [0.0, 0.02], None)
    assert len(f) == len(FEATURE_NAMES) and f[-1] == 0.0


def test_edge_probes_leave_the_rest_of_the_plan_as_it_was() -> None:
    plain = sample_plan(300, seed=3)
    edged = sample_plan(300, seed=3, edge_share=0.3)
    assert [dataclasses.replace(p, region_dx=0.0, region_dy=0.0) for p in edged] == plain
    edges = [p for p in edged if p.edge_inset is not None]
    assert 60 <= len(edges) <= 120
    for p in edges:
        assert (p.region_dx == 0.0) != (p.region_dy == 0.0)  # towards one edge
        assert min(abs(p.edge_inset - e) for e in EDGE_INSETS) < 1e-12
    assert {round(p.edge_inset, 4) for p in edges} == {round(e, 4) for e in EDGE_INSETS}
    assert all(p.edge_inset is None for p in plain)
    with pytest.raises(DatasetError, match="edge-share"):
        sample_plan(10, seed=3, edge_share=1.5)


def test_a_dataset_without_the_new_columns_is_refused_with_what_to_do(tmp_path) -> None:
    src = (data_dir("probes") / "probes.csv").read_text().splitlines()
    header = src[0].split(",")
    k = header.index("give_way")
    old = [",".join(c for j, c in enumerate(line.split(",")) if j != k) for line in src[:5]]
    path = tmp_path / "old.csv"
    path.write_text("\n".join(old) + "\n")
    with pytest.raises(DatasetError, match=r"old\.csv: missing column 'give_way' .*make it again"):
        read_dataset(path)


@pytest.fixture(scope="module")
def shipped() -> cs.SVMDetector:
    return cs.load()


@pytest.mark.parametrize("name", ["probes.csv", "probes_pybullet.csv"])
def test_the_shipped_datasets_hold_edge_probes_and_a_walk_decides_them(name, shipped) -> None:
    """The shipped model is the paper's four features, trained on datasets with edge probes;
    a walk decides a push by it and by the give-way rule. On the centred probes it misses
    nothing; on the edge probes it misses only rim breaks that the wood carried, and rejects
    no sound push."""
    data = read_dataset(data_dir("probes") / name)
    meta = json.loads((data_dir("probes") / name).with_suffix(".json").read_text())
    edge = data.edge
    assert meta["edge_probes"]["probes"] == int(edge.sum()) >= 500
    assert meta["edge_probes"]["collapsed"] == int(data.y[edge].sum()) > 50
    assert shipped.features == PAPER_FEATURES and shipped.card["feature_set"] == "paper"
    walk = shipped.predict(shipped.select(data.X)) | data.gave_way
    missed = (data.y == 1) & (walk == 0)
    print(f"\n{name}: missed {int(missed[edge].sum())} of {int(data.y[edge].sum())} edge collapses")
    assert not missed[~edge].any()
    assert missed[edge].sum() <= 3
    assert not ((data.y == 0) & (walk == 1)).any()
    # what is missed shows no break: the push ends carrying nearly its peak
    X = data.X[missed]
    assert (X[:, 3] > 0.8 * X[:, 0]).all()


def test_a_push_caught_by_an_edge_on_pybullet_is_decided_collapsed(shipped) -> None:
    """A styrofoam tile under the foot's back 30 mm, the wood beside it under the rest: the
    tile breaks at about 11 N and the foot comes to rest on the wood, so the push ends
    carrying nearly its peak, as a sound push does. give_way sees the fall, and a walk
    decides it collapsed by the give-way rule."""
    from bt_probe.behaviours.probing import decide
    from bt_probe.run.probe_generation import Prober

    p = dataclasses.replace(
        sample_plan(1, seed=0)[0],
        material="styrofoam",
        stiffness_scale=1.0,
        strength_scale=1.0,
        damping_scale=1.0,
        target_force=40.0,
        noise_n=0.0,
        region_dx=PROBE_REGION_SIZE / 2 - 0.015,
    )
    with Prober("pybullet") as prober:
        profile, collapsed = prober.push(p)
    fmax, _, _, f_end, fall = profile.features()
    print(f"\nmax {fmax:.2f} N, end {f_end:.2f} N, give_way {fall:.3f}")
    assert collapsed
    assert f_end > 0.8 * fmax  # caught: the end force is that of a held push
    assert fall > 0.3 and gave_way(profile)
    # the rule's to decide: the SVM is not taught such pushes (`training.svm_rows`), and a
    # walk decides by both
    assert not shipped.decide(profile).collapsed
    verdict = decide(shipped, profile, p.target_force, 0.5)
    assert verdict.outcome == "collapsed" and verdict.decision.detector == "svm+give-way"


def test_a_model_with_give_way_trains_loads_and_decides(tmp_path) -> None:
    data = read_dataset(data_dir("probes") / "probes.csv")
    small = dataclasses.replace(
        data,
        X=data.X[::6],
        y=data.y[::6],
        materials=data.materials[::6],
        params={k: v[::6] for k, v in data.params.items()},
        gave_way=data.gave_way[::6],
    )
    grid = {"svc__C": [10.0], "svc__gamma": ["scale"]}
    model, card = training.train(small, seed=0, param_grid=grid, feature_set="partial")
    assert card["features"] == list(FEATURE_NAMES) and card["feature_units"][-1] == "1"
    path, cpath = cs.save(model, card, tmp_path / "partial.skops")
    det = cs.load(path)
    assert det.features == FEATURE_NAMES and det.one_probe is not None
    profile = ProbeProfile(_times(len(BALSA)), BALSA, [0.0004 * k for k in range(len(BALSA))])
    decision = det.decide(profile)
    assert len(decision.features) == len(FEATURE_NAMES)  # a record keeps every feature
    p = det.probability(np.array(decision.features))
    assert decision.probability == pytest.approx(float(p[0]), abs=1e-6)
    # a card that names a feature bt_probe does not know is refused, naming the card
    bad = json.loads(cpath.read_text())
    bad["features"] = ["max_force", "mystery"]
    cpath.write_text(json.dumps(bad))
    with pytest.raises(
        cs.ModelError, match=r"partial\.card\.json: features: unknown feature 'mystery'"
    ):
        cs.load(path)
    with pytest.raises(cs.ModelError, match="unknown feature set"):
        training.train(small, feature_set="nine")


def test_the_svm_is_not_taught_the_edge_pushes_the_rule_decides(shipped) -> None:
    """An edge push the give-way rule sees give way is the rule's: taught to the SVM, such
    pushes (caught by the wood at a fraction of their target) made a push that merely
    levelled off short read as a collapse (`test_behaviours`: ...levels_off_short_untested)."""
    from bt_probe.collapse.training import svm_rows

    left = 0
    for name in ("probes.csv", "probes_pybullet.csv"):
        data = read_dataset(data_dir("probes") / name)
        rows = svm_rows(data)
        assert rows[~data.edge].all()  # every centred probe is taught
        assert not rows[data.edge & (data.gave_way == 1)].any()
        assert rows[data.edge & (data.gave_way == 0)].all()
        left += int((~rows).sum())
    assert shipped.card["left_to_the_give_way_rule"]["probes"] == left > 100
    # a push that levels off at 6 N on sound ground, as the walk's test robot makes it
    short = np.array([[6.0, 0.0011, 0.0011, 6.0, 0.0]])
    assert shipped.probability(shipped.select(short))[0] < 0.2

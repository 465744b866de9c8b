"""The SVM collapse detector (issue 5): datasets, the fast PyBullet prober, training, safe
loading, the shipped model, use in a walk."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import skops.io as sio

from bt_probe.collapse import evaluation, training
from bt_probe.collapse import svm as cs
from bt_probe.collapse.dataset import (
    COLUMNS,
    PAPER_MATERIALS,
    DatasetError,
    read_dataset,
    sample_plan,
)
from bt_probe.collapse.features import DEFAULT_FEATURE_SET, FEATURE_SETS
from bt_probe.collapse.profile import ProbeProfile
from bt_probe.files.resources import data_dir

DATA = Path(__file__).resolve().parents[1] / "bt_probe" / "data" / "probes" / "probes.csv"
PB_DATA = DATA.with_name("probes_pybullet.csv")


@pytest.fixture(scope="module")
def data():
    return read_dataset(DATA)


@pytest.fixture(scope="module")
def trained(data):
    return training.train(data, seed=0)


@pytest.fixture(scope="module")
def shipped():
    return cs.load()


def test_shipped_dataset_covers_the_papers_surfaces(data):
    meta = json.loads(DATA.with_suffix(".json").read_text())
    assert meta["backend"] == "kinematic" and "kinematic-backend data" in meta["note"]
    assert len(data) >= 2000 and DATA.stat().st_size < 300_000
    assert set(PAPER_MATERIALS) <= set(data.materials.tolist())
    for m in ("wood", "hard_ice", "gravel", "sand"):
        assert data.y[data.materials == m].sum() == 0, m
    for m in ("styrofoam", "peat", "thin_ice"):
        assert data.y[data.materials == m].sum() > 0, m


def test_cv_accuracy_and_no_collapse_classed_safe(trained):
    _, card = trained
    cv = card["cv_accuracy"]
    print(f"\nCV {cv['per_fold']} mean {cv['mean']:.4f} std {cv['std']:.4f}")
    print(f"held-out {card['held_out']['confusion']}")
    assert cv["folds"] == 5 and len(cv["per_fold"]) == 5
    assert cv["mean"] >= 0.99
    # every collapse classed safe is an edge probe: a rim break the wood beside it carried
    assert card["held_out"]["centred"]["collapsed_classed_safe"] == 0
    assert card["held_out"]["edge"]["collapsed_classed_safe"] <= 3
    assert card["features"] == list(FEATURE_SETS[DEFAULT_FEATURE_SET])
    for key in ("sha256", "n", "counts"):
        assert key in card["dataset"]
    assert {"scikit-learn", "skops", "numpy"} <= set(card["versions"])


def test_shipped_model_matches_the_shipped_dataset(data, shipped):
    assert data.sha256 in cs.dataset_hashes(shipped.card)
    assert shipped.card["held_out"]["centred"]["collapsed_classed_safe"] == 0


def test_leave_one_material_out_table(data, shipped):
    p = shipped.card["params"]
    rows = evaluation.leave_one_material_out(data, p["C"], p["gamma"])
    print("\n" + evaluation.lomo_markdown(rows))
    assert {r["material"] for r in rows} == set(data.materials.tolist())
    for r in rows:
        assert 0.0 <= r["accuracy"] <= 1.0
        assert r["collapsed_detected"] + r["collapsed_missed"] == r["collapsed"]


def test_save_load_round_trip_gives_the_same_decisions(tmp_path, trained, data):
    model, card = trained
    path, cpath = cs.save(model, card, tmp_path / "m.skops")
    assert cpath == tmp_path / "m.card.json" and json.loads(cpath.read_text())["seed"] == 0
    det = cs.load(path)
    X = det.select(data.X[:200])
    np.testing.assert_array_equal(det.predict(X), cs.SVMDetector(model).predict(X))


def _hostile(x):
    return x


class Gadget:
    def __init__(self) -> None:
        self.value = 1


@pytest.mark.parametrize("obj", [_hostile, Gadget()], ids=["function", "custom-class"])
def test_model_file_with_an_unexpected_type_is_refused(tmp_path, obj):
    bad = tmp_path / "bad.skops"
    sio.dump(obj, bad)
    with pytest.raises(cs.ModelError) as e:
        cs.load(bad)
    msg = str(e.value)
    assert str(bad) in msg and "unexpected type" in msg and "\n" not in msg
    assert ("_hostile" in msg) or ("Gadget" in msg)


def test_model_file_with_another_sklearn_estimator_is_refused(tmp_path):
    from sklearn.linear_model import LogisticRegression

    bad = tmp_path / "lr.skops"
    sio.dump(LogisticRegression().fit(np.random.rand(20, 4), np.arange(20) % 2), bad)
    with pytest.raises(cs.ModelError, match="LogisticRegression"):
        cs.load(bad)


def test_not_a_model_file_is_refused(tmp_path):
    bad = tmp_path / "x.skops"
    bad.write_text("hello")
    with pytest.raises(cs.ModelError, match="not a skops model file"):
        cs.load(bad)


def _csv(tmp_path, drop=None, nan=None):
    lines = DATA.read_text().splitlines()[:20]
    header = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:]]
    if drop:
        k = header.index(drop)
        header.pop(k)
        for r in rows:
            r.pop(k)
    if nan:
        rows[3][header.index(nan)] = "nan"
    p = tmp_path / "d.csv"
    p.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")
    return p


@pytest.mark.parametrize("col", ["end_disp", "collapsed", "target_force"])
def test_dataset_missing_column_is_refused(tmp_path, col):
    with pytest.raises(DatasetError, match=f"missing column '{col}'"):
        read_dataset(_csv(tmp_path, drop=col))


@pytest.mark.parametrize("col", ["max_force", "noise_n"])
def test_dataset_nan_is_refused_naming_the_column(tmp_path, col):
    with pytest.raises(DatasetError, match=f"column '{col}'") as e:
        read_dataset(_csv(tmp_path, nan=col))
    assert ":5:" in str(e.value) and "\n" not in str(e.value)


def test_generated_probes_are_labelled_by_ground_truth():
    from bt_probe.run.probe_generation import generate

    plan = sample_plan(14, seed=3)
    rows = generate(plan)
    assert [r.params for r in rows] == plan
    for r in rows:
        if r.params.material in ("wood", "hard_ice", "gravel", "sand"):
            assert not r.collapsed
        if r.collapsed:  # the load falls away once the region gives way
            assert r.features[3] < 0.3 * r.features[0]
    assert set(COLUMNS) == set(rows[0].as_csv())


@pytest.mark.parametrize(("backend", "n"), [("kinematic", 70), ("pybullet", 14)])
def test_the_shipped_svm_decides_probes_pushed_at_the_spot_speed(backend, n, shipped):
    """A robot with `motion.spot_speed` pushes the spots around a region-aware probe's point
    at it: 5 cm/s is 2.5 times the speed of every probe the SVM was trained on. Its four
    features are forces and displacements, not times, and it still decides such probes right
    on both backends (the whole check, 700 probes a backend: docs/classifier.md)."""
    from bt_probe.model.robot_description import load_robot
    from bt_probe.run.probe_generation import generate

    motion = load_robot("hexapod").motion
    spot_speed = 0.05
    assert spot_speed > 2 * motion.probe_speed
    plan = sample_plan(n, seed=11)
    fast = generate(plan, backend, speed=spot_speed)
    X = np.array([r.features for r in fast])
    y = np.array([r.collapsed for r in fast], dtype=int)
    assert 0 < y.sum() < n  # both kinds of ground, or the check says nothing
    assert np.array_equal(shipped.predict(shipped.select(X)), y)
    # the speed is the push's: a sound probe reaches its force sooner (kinematic: 2.5 times
    # as soon; PyBullet, where the leg and the body give a little: about 1.6 times)
    from bt_probe.run.probe_generation import Prober

    wood = next(p for p in plan if p.material == "wood")
    durations = []
    for speed in (None, spot_speed):
        with Prober(backend, speed=speed) as prober:
            profile, collapsed = prober.push(wood)
        assert not collapsed and profile.hold_start is not None
        durations.append(profile.hold_start - profile.time[0])
    assert durations[1] < 0.75 * durations[0], durations


def test_detector_decides_a_profile(shipped):
    firm = ProbeProfile()
    soft = ProbeProfile()
    for k in range(40):
        firm.add(0.02 * k, min(40.0, 2.0 * k), min(0.02, 0.0005 * k))
        soft.add(0.02 * k, 12.0 if k < 20 else 0.0, 0.0005 * k * (1 if k < 20 else 2))
    d = shipped.decide(firm)
    assert not d.collapsed and d.detector == "svm" and 0.0 <= d.probability <= 1.0
    assert shipped.decide(soft).collapsed


def test_svm_in_a_walk_detects_every_collapse(shipped):
    from bt_probe.run.runner import RunSpec, run

    result, record = run(RunSpec(testbed="experiment-a"), progress=False, detector=shipped)
    assert result.outcome == "crossed"
    assert result.collapses_encountered == 3 and result.collapses_detected == 3
    assert {p["detector"] for p in record["probes"]} == {"svm"}


# -- the PyBullet dataset, the fast prober and the shipped model trained on both ---------------


@pytest.fixture(scope="module")
def pb_data():
    return read_dataset(PB_DATA)


def test_shipped_pybullet_dataset(pb_data):
    meta = json.loads(PB_DATA.with_suffix(".json").read_text())
    assert meta["backend"] == "pybullet" and "--backend pybullet" in meta["command"]
    assert f"--seed {meta['seed']}" in meta["command"] and f"--n {meta['n']}" in meta["command"]
    assert meta["sha256"] == pb_data.sha256 and meta["n"] == len(pb_data) >= 2000
    mats = set(pb_data.materials.tolist())
    assert len(mats) >= 7 and set(PAPER_MATERIALS) <= mats
    for m in ("wood", "hard_ice", "gravel", "sand"):
        assert pb_data.y[pb_data.materials == m].sum() == 0, m
    for m in ("styrofoam", "peat", "thin_ice"):
        assert pb_data.y[pb_data.materials == m].sum() > 0, m
    for m, c in meta["counts"].items():
        sel = pb_data.materials == m
        assert (int(sel.sum()), int(pb_data.y[sel].sum())) == (c["probes"], c["collapsed"])


def test_shipped_model_card_names_both_datasets(data, pb_data, shipped):
    card = shipped.card
    assert set(cs.dataset_hashes(card)) == {data.sha256, pb_data.sha256}
    per = card["cv_accuracy"]["per_source"]
    assert set(per) == {"kinematic", "pybullet"}
    assert card["cv_accuracy"]["folds"] == 5 and card["cv_accuracy"]["mean"] >= 0.99
    assert all(v["mean"] >= 0.99 and len(v["per_fold"]) == 5 for v in per.values())
    held = card["held_out"]
    assert held["centred"]["collapsed_classed_safe"] == 0
    assert held["collapsed_classed_safe"] == held["edge"]["collapsed_classed_safe"] <= 6
    assert held["confusion"]["true_safe_pred_collapsed"] == 0
    assert "CalibratedClassifierCV" in card["model"]


@pytest.mark.parametrize("which", ["kinematic", "pybullet"])
def test_shipped_model_classifies_the_shipped_datasets(which, data, pb_data, shipped):
    d = data if which == "kinematic" else pb_data
    pred = shipped.predict(shipped.select(d.X))
    acc = float(np.mean(pred == d.y))
    missed = int(((d.y == 1) & (pred == 0)).sum())
    print(f"\n{which}: accuracy {acc:.4f}, collapses classed safe {missed}")
    assert acc >= 0.99


def test_the_pipeline_uses_nothing_deprecated():
    import warnings

    rng = np.random.default_rng(0)
    X = rng.normal(size=(120, 4))
    y = (X[:, 0] + X[:, 3] > 0).astype(int)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        warnings.simplefilter("error", DeprecationWarning)
        det = cs.SVMDetector(training.pipeline(10.0, "scale").fit(X, y))
        assert det.probability(X[:3]).shape == (3,)
    assert det.svc.C == 10.0


@pytest.fixture(scope="module")
def pb_prober():
    from bt_probe.run.probe_generation import Prober

    with Prober("pybullet") as prober:
        yield prober


def _pb_plan():
    """Two collapsible probes: thin ice that gives way, thin ice too strong for the push."""
    import dataclasses

    plan = sample_plan(7, seed=1)
    ice = next(p for p in plan if p.material == "thin_ice")
    breaks = dataclasses.replace(ice, strength_scale=0.8, target_force=40.0)
    holds = dataclasses.replace(ice, strength_scale=1.3, target_force=22.0)
    return breaks, holds


def test_fast_pybullet_prober_repeats_exactly(pb_prober):
    breaks, holds = _pb_plan()
    a1, b1, a2, b2 = (pb_prober.probe(p) for p in (breaks, holds, breaks, holds))
    assert a1.collapsed and not b1.collapsed
    # restored from the same snapshot: bit-identical, whatever ran in between
    assert (a1.collapsed, a1.features) == (a2.collapsed, a2.features)
    assert (b1.collapsed, b1.features) == (b2.collapsed, b2.features)
    from bt_probe.model.materials import load_materials

    with pytest.raises(ValueError, match="cannot change kind"):
        pb_prober.world("styrofoam").backend.set_region_material(0, load_materials()["wood"])


def test_fast_pybullet_probe_agrees_with_the_full_probestep(pb_prober):
    from bt_probe.run.probe_generation import probe_full

    breaks, _ = _pb_plan()
    fast = pb_prober.probe(breaks)
    full = probe_full(breaks, "pybullet", pb_prober.materials)
    diff = np.array(fast.features) - np.array(full.features)
    print(f"\nfast {fast.features}\nfull {full.features}\ndiff {diff}")
    # A non-collapsible tile gives bit-identical features; a held tile differs a little: the
    # fresh holding constraint of a restore is solved after the joint motors, the original
    # one before them, which moves a release by a physics step or so (21 probes: labels all
    # agree, max force within 1.7 N, displacements within 0.4 mm).
    assert fast.collapsed == full.collapsed
    assert abs(diff[0]) <= 0.1 * full.features[0] + 0.5  # N
    assert np.all(np.abs(diff[1:3]) <= 1e-3)  # m
    assert abs(diff[3]) <= 0.1 * abs(full.features[3]) + 1.0  # N


def test_generate_gives_the_same_rows_for_any_number_of_workers():
    from bt_probe.run.probe_generation import CHUNK, generate

    plan = sample_plan(2 * CHUNK + 3, seed=4)
    done: list[int] = []
    parallel = generate(plan, "kinematic", workers=2, progress=done.append)
    assert parallel == generate(plan, "kinematic", workers=1)
    assert [r.params for r in parallel] == plan and done[-1] == len(plan)


def test_one_probe_arithmetic_matches_predict_proba_on_every_shipped_probe(shipped):
    files = ("probes.csv", "probes_pybullet.csv")
    X = shipped.select(np.vstack([read_dataset(data_dir("probes") / f).X for f in files]))
    one = shipped.one_probe
    assert one is not None  # the shipped card holds the decision's numbers for this file
    reference = shipped.probability(X)  # scikit-learn's predict_proba on the skops model
    one_by_one = np.array([one.probability(x) for x in X])
    np.testing.assert_allclose(one_by_one, reference, rtol=0, atol=1e-12)
    assert np.array_equal(one_by_one >= shipped.threshold, reference >= shipped.threshold)
    built_here = cs._OneProbe.of(shipped.model)  # the numbers straight from the model
    assert built_here is not None
    assert built_here.to_card(shipped.model_sha256) == shipped.card["decision"]


def test_a_walk_decides_without_scikit_learn_and_a_stale_card_is_not_trusted(tmp_path):
    code = (
        "import sys\n"
        "from bt_probe.collapse.svm import load\n"
        "d = load()\n"
        "from bt_probe.collapse.profile import ProbeProfile\n"
        "p = ProbeProfile([0.0, 0.1], [30.0, 31.0], [0.001, 0.001])\n"
        "d.decide(p)\n"
        "print('sklearn' in sys.modules, 'skops' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ["False", "False"], out.stderr
    # the card beside another model file: its numbers are not used, the model file is loaded
    model = tmp_path / "m.skops"
    model.write_bytes(cs.default_model_path().read_bytes() + b"")
    card = json.loads(cs.card_path_for(cs.default_model_path()).read_text())
    card["decision"]["model_sha256"] = "0" * 64
    cs.card_path_for(model).write_text(json.dumps(card))
    stale = cs.load(model)
    assert stale.one_probe is not None and stale._model is not None  # loaded in full
    card["decision"]["model_sha256"] = stale.model_sha256
    card["decision"]["scale"] = [1.0, 2.0]
    cs.card_path_for(model).write_text(json.dumps(card))
    with pytest.raises(cs.ModelError, match=r"m\.card\.json: decision\.scale: shape"):
        cs.load(model)


def test_give_way_finds_a_push_caught_by_an_edge() -> None:
    """The force of a push across a patch's edge (from the kinematic double-collapse walk):
    rises to 9 N, falls to nothing as the patch breaks, rises to 52 N on the wood beside it."""
    from bt_probe.collapse.give_way import GIVE_WAY_MIN_PEAK, gave_way
    from bt_probe.collapse.profile import ProbeProfile

    def profile(force: list[float]) -> ProbeProfile:
        p = ProbeProfile()
        for k, f in enumerate(force):
            p.add(0.02 * k, f, 0.0004 * k)
        return p

    caught = [0.4, 6.1, 6.1, 9.1, 0.0, 0.0, 0.0, 51.9, 51.9, 51.9]
    assert gave_way(profile(caught))
    sound = [0.4, 3.0, 8.0, 15.0, 24.0, 33.0, 41.0, 45.0, 44.8, 44.9, 44.7]
    assert not gave_way(profile(sound))
    # a first touch's wobble below the minimum peak is no give-way
    assert not gave_way(profile([0.5, GIVE_WAY_MIN_PEAK - 0.1, 1.0, 10.0, 20.0, 20.0]))
    # a sound push that levels off and sags a little holds
    assert not gave_way(profile([2.0, 10.0, 20.0, 30.0, 28.0, 26.0, 25.0]))


def test_give_way_finds_a_dip_while_the_foot_is_still_driven_down() -> None:
    """PyBullet, experiment B region I (k = 29.6 cm, seed 5): FR's push 4 mm inside a balsa
    patch; the patch broke at 37.3 N while the panel's corner held the foot. The dip (8 %)
    came while the foot was still going down; the 6 % sag when it stopped is no give-way."""
    from bt_probe.collapse.give_way import gave_way
    from bt_probe.collapse.profile import ProbeProfile

    force = [2.79, 8.45, 11.06, 13.26, 15.28, 17.38, 18.98, 20.96, 22.77, 24.53, 26.05,
             27.93, 29.67, 31.37, 33.07, 34.79, 37.33, 34.37, 36.35, 39.19, 40.67, 41.69,
             42.72, 43.68, 41.04, 41.29, 41.31, 41.2, 41.32, 41.29]  # fmt: skip
    hold_at = force.index(43.68)

    def profile(samples: list[float], hold: int | None) -> ProbeProfile:
        p = ProbeProfile()
        for k, f in enumerate(samples):
            p.add(0.02 * k, f, 0.0004 * k)
        p.hold_start = None if hold is None else 0.02 * hold
        return p

    assert gave_way(profile(force, hold_at))
    # the same push on sound ground: no break, the sag at the hold only
    sound = [*force[:16], 36.5, 38.2, 39.9, 41.6, 43.3, 43.68, 41.04, 41.29, 41.31, 41.2]
    assert not gave_way(profile(sound, sound.index(43.68)))
    # without knowing when the hold began, only the old rule speaks: an 8 % dip is not a halving
    assert not gave_way(profile(force, None))
    # a dip after the foot stopped is the hold's sag, however placed
    assert not gave_way(profile(force, force.index(37.33) - 1))


def test_a_foot_landing_at_the_spot_speed_bounces_without_giving_way() -> None:
    """PyBullet, experiment A (jitter 2 cm) run 6: FL's push at 5 cm/s on a sound follower
    spot, one sample per 1/48 s. The foot bounced as it landed (12.7 N, then 12.0: 5.4 % of
    the peak, 0.04 s after the touch) and the rule stopped a sound walk. A fall in the first
    PUSH_DROP_SETTLE after the touch is the landing; the same fall later is a break."""
    from bt_probe.collapse.give_way import PUSH_DROP_SETTLE, gave_way
    from bt_probe.collapse.profile import ProbeProfile

    dt = 1.0 / 48.0
    force = [4.28, 12.7, 12.01, 14.5, 23.92, 29.12, 32.53, 35.06, 39.37, 44.14, 47.96, 51.2,
             58.77, 49.91, 52.3, 53.6, 54.0, 53.8]  # fmt: skip
    hold_at = force.index(58.77)

    def profile(samples: list[float]) -> ProbeProfile:
        p = ProbeProfile()
        for k, f in enumerate(samples):
            p.add(10.0 + dt * k, f, 0.00104 * k)
        p.hold_start = 10.0 + dt * hold_at
        return p

    assert 2 * dt < PUSH_DROP_SETTLE
    assert not gave_way(profile(force))
    # the same fall once the foot has settled (after the 7th sample, 0.15 s in) is a break
    late = [*force[:7], 32.53 - 2.5, *force[7:]]
    assert late[7] < late[6] - 0.05 * max(late[:7])
    assert gave_way(profile(late[: len(force)]))


def test_a_push_sensed_with_noise_is_decided_by_what_the_noise_cannot_make(shipped) -> None:
    """A real robot senses the foot's force with noise (its servos' currents; the SVM is
    trained on features with up to 1.5 N of it). Kinematic probes of the paper's seven
    surfaces, each force sample given seeded Gaussian noise: with the noise declared
    (`ProbeProfile.noise`, the robot file's `control.force_noise`) every probe is decided
    as the ground truth says; with it not declared, chance falls from one sample to the
    next read as a give-way and sound ground is rejected."""
    from dataclasses import replace

    from bt_probe.behaviours.probing import decide
    from bt_probe.run.probe_generation import Prober

    plan = sample_plan(28, seed=21)
    with Prober("kinematic") as prober:
        pushed = [(p, *prober.push(p)) for p in plan]
    assert {p.material for p, _, _ in pushed} == set(PAPER_MATERIALS)
    assert 0 < sum(c for _, _, c in pushed) < len(pushed)
    rng = np.random.default_rng(4)
    rejected_sound = 0
    for sigma in (0.5, 1.0, 1.5):
        for p, profile, collapsed in pushed:
            assert profile.noise == 0.0  # the kinematic robot senses exactly
            force = list(np.asarray(profile.force) + rng.normal(0.0, sigma, len(profile.force)))
            noisy = replace(profile, force=force, noise=sigma)
            verdict = decide(shipped, noisy, p.target_force, 0.5)
            assert (verdict.outcome == "collapsed") == collapsed, (p, sigma, verdict)
            if not collapsed and sigma == 1.0:
                bare = decide(shipped, replace(noisy, noise=0.0), p.target_force, 0.5)
                rejected_sound += bare.outcome == "collapsed"
    assert rejected_sound >= 8  # of 17 sound probes (16 here): the bare rule under 1 N of noise


def test_give_way_holds_for_every_shipped_sound_probe_it_can_see() -> None:
    """No sound probe of a kinematic walk on flat ground gives way (PyBullet's walks are
    checked by the PyBullet tests)."""
    from bt_probe.run.runner import RunSpec, run

    result, record = run(RunSpec(tree="probe_walk", testbed="flat"), progress=False)
    assert result.outcome == "crossed"
    assert record["probes"] and not any(p["collapsed"] for p in record["probes"])
    assert not any("give-way" in (p["detector"] or "") for p in record["probes"])

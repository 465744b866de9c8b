"""Collapse detection by SVM (paper Sec. IV-C): train, save, load, decide.

The model is a scikit-learn Pipeline: `StandardScaler`, then an RBF `SVC` whose decision value
is turned into P(collapsed) by a sigmoid (Platt scaling) fitted on out-of-fold decisions,
`CalibratedClassifierCV(SVC(...), method="sigmoid", ensemble=False)`: one SVC fitted on all
the training data, as `SVC(probability=True)` did before scikit-learn 1.9 deprecated it (gone
in 1.11; 1.9 names this as its replacement). It works on the four probe features
(`bt_probe.collapse.profile.FEATURE_NAMES`).

`train` takes one dataset or several (the shipped model: PyBullet and kinematic probes, so
the detector works on either backend). It picks C and gamma by a seeded, stratified 5-fold
grid search on a training split, fits the pipeline there, and measures it twice: 5-fold
stratified CV on the whole data, and the confusion matrix on a held-out stratified test
split the model never saw, each overall and per source dataset. Splits are stratified on
(source, label), so every fold has each dataset's share of collapses. The result is the model
and its *card*: a JSON-able dict of everything needed to trust (or distrust) it, with every
dataset's sha256.

Files: the model is a skops file (`skops.io`, never pickle); the card is JSON beside it
(`collapse_svm.skops` -> `collapse_svm.card.json`). `load` reads the file's schema first and
refuses any object type outside `ALLOWED_TYPES` (a `ModelError` naming the file and the
type) before skops builds anything, then loads with `trusted=` the same explicit list, and
checks the pipeline is the one expected (a model file of the earlier
`Pipeline(StandardScaler, SVC(probability=True))` form still loads while scikit-learn has it).

`SVMDetector.decide(profile) -> Decision` is the detector interface ProbeStep takes.
"""

from __future__ import annotations

import hashlib
import json
import platform
import warnings
import zipfile
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.collapse.dataset import Dataset
from bt_probe.collapse.profile import FEATURE_NAMES, Decision, ProbeProfile
from bt_probe.errors import BtProbeError

CLASSES = ("not_collapsed", "collapsed")
#: Grid searched for the RBF SVM (C, gamma); gamma "scale" is 1 / (n_features * var(X)).
PARAM_GRID = {"svc__C": [1.0, 10.0, 100.0, 1000.0], "svc__gamma": ["scale", 0.1, 1.0]}
TEST_SIZE = 0.25
FOLDS = 5
#: Folds of the out-of-fold decisions the sigmoid is fitted on (inside the training data).
CALIBRATION_FOLDS = 5
#: A probe is a collapse when P(collapsed) reaches this.
THRESHOLD = 0.5

#: Every type a model file may contain: the pipeline, its two steps and the plain containers
#: and numpy values their fitted state is made of. Anything else is refused on load.
ALLOWED_TYPES = (
    "builtins.dict",
    "builtins.list",
    "builtins.str",
    "builtins.tuple",
    "builtins.int",
    "builtins.float",
    "builtins.bool",
    "builtins.NoneType",
    "numpy.float64",
    "numpy.int32",
    "numpy.int64",
    "numpy.ndarray",
    "numpy.dtype",
    "sklearn.pipeline.Pipeline",
    "sklearn.preprocessing._data.StandardScaler",
    "sklearn.calibration.CalibratedClassifierCV",
    "sklearn.calibration._CalibratedClassifier",
    "sklearn.calibration._SigmoidCalibration",
    "sklearn.svm._classes.SVC",
)


class ModelError(BtProbeError):
    """A model file cannot be used: missing, malformed, or holding a type not expected."""


def default_model_path() -> Path:
    """The shipped model (trained on the shipped PyBullet and kinematic datasets)."""
    return Path(str(resources.files("bt_probe") / "data" / "models" / "collapse_svm.skops"))


def card_path_for(model_path: str | Path) -> Path:
    p = Path(model_path)
    return p.with_name(p.stem + ".card.json")


class SVMDetector:
    """Collapse when the SVM's P(collapsed) for the probe's features reaches `threshold`."""

    name = "svm"

    def __init__(self, model: Any, threshold: float = THRESHOLD, card: dict | None = None) -> None:
        self.model = model
        self.threshold = threshold
        self.card = card or {}
        self._col = int(list(model.classes_).index(1))
        self.model_sha256: str | None = None

    @property
    def svc(self) -> Any:
        """The fitted SVC inside the pipeline (C, gamma, support vectors)."""
        return svc_of(self.model)

    def probability(self, features: np.ndarray) -> np.ndarray:
        """P(collapsed) for rows of features (n x 4)."""
        return self.model.predict_proba(np.asarray(features, dtype=float).reshape(-1, 4))[
            :, self._col
        ]

    def predict(self, features: np.ndarray) -> np.ndarray:
        """1 (collapsed) or 0 for rows of features, by the same rule as `decide`."""
        return (self.probability(features) >= self.threshold).astype(int)

    def decide(self, profile: ProbeProfile) -> Decision:
        f = profile.features()
        p = float(self.probability(f)[0])
        return Decision(p >= self.threshold, tuple(float(v) for v in f), round(p, 6), self.name)


def _svc_pipeline(C: float = 1.0, gamma: Any = "scale") -> Any:
    """Scaling + SVC, no probabilities: what the grid search scores (by accuracy)."""
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    return Pipeline([("scale", StandardScaler()), ("svc", SVC(C=C, gamma=gamma))])


def _pipeline(C: float = 1.0, gamma: Any = "scale") -> Any:
    """The shipped form: scaling + SVC with a sigmoid on its decision value (P(collapsed))."""
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    calibrated = CalibratedClassifierCV(
        SVC(C=C, gamma=gamma), method="sigmoid", cv=CALIBRATION_FOLDS, ensemble=False
    )
    return Pipeline([("scale", StandardScaler()), ("svc", calibrated)])


def svc_of(model: Any) -> Any:
    """The SVC of a pipeline of either form (calibrated, or the earlier SVC(probability))."""
    last = model.steps[-1][1]
    inner = getattr(last, "calibrated_classifiers_", None)
    if inner:
        return inner[0].estimator
    return getattr(last, "estimator", last)


def _fit(model: Any, X: np.ndarray, y: np.ndarray) -> Any:
    return model.fit(X, y)


def versions() -> dict[str, str]:
    import sklearn
    import skops

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scikit-learn": sklearn.__version__,
        "skops": skops.__version__,
    }


def _confusion(y_true: np.ndarray, y_pred: np.ndarray) -> dict[str, int]:
    return {
        "true_safe_pred_safe": int(np.sum((y_true == 0) & (y_pred == 0))),
        "true_safe_pred_collapsed": int(np.sum((y_true == 0) & (y_pred == 1))),
        "true_collapsed_pred_safe": int(np.sum((y_true == 1) & (y_pred == 0))),
        "true_collapsed_pred_collapsed": int(np.sum((y_true == 1) & (y_pred == 1))),
    }


def _counts(data: Dataset) -> dict[str, dict[str, int]]:
    out = {}
    for m in sorted(set(data.materials.tolist())):
        sel = data.materials == m
        out[m] = {"probes": int(sel.sum()), "collapsed": int(data.y[sel].sum())}
    return out


def source_name(data: Dataset) -> str:
    """What a dataset is called in a card: the backend its JSON beside it names, else the
    file's stem (`probes_pybullet.csv` + `.json` with backend "pybullet" -> "pybullet")."""
    path = Path(data.source)
    try:
        meta = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
        backend = meta.get("backend") if isinstance(meta, dict) else None
    except (OSError, ValueError):
        backend = None
    return str(backend) if isinstance(backend, str) and backend else path.stem


def _dataset_entry(name: str, data: Dataset) -> dict:
    return {
        "source": name,
        "file": Path(data.source).name,
        "sha256": data.sha256,
        "n": len(data),
        "collapsed": int(data.y.sum()),
        "counts": _counts(data),
    }


def _scores(y: np.ndarray, pred: np.ndarray) -> dict:
    conf = _confusion(y, pred)
    return {
        "n": len(y),
        "accuracy": round(float(np.mean(pred == y)), 6),
        "confusion": conf,
        "collapsed_classed_safe": conf["true_collapsed_pred_safe"],
    }


def train(
    data: Dataset | Sequence[Dataset],
    seed: int = 0,
    param_grid: dict[str, list] | None = None,
) -> tuple[Any, dict]:
    """Grid-search, fit and measure the SVM on `data` (one dataset or several); returns
    (pipeline, card).

    Several datasets are trained on together; the card keeps each one's hash and its own CV
    and held-out figures. The pipeline is fitted on the training split only, so the card's
    held-out confusion is that of the shipped model on probes it never saw.
    """
    from sklearn.model_selection import GridSearchCV, StratifiedKFold, train_test_split

    sets = [data] if isinstance(data, Dataset) else list(data)
    if not sets:
        raise ModelError("no dataset to train on")
    names: list[str] = []
    for d in sets:
        name = source_name(d)
        while name in names:
            name += "+"
        names.append(name)
    X = np.vstack([d.X for d in sets])
    y = np.concatenate([d.y for d in sets])
    src = np.concatenate([np.full(len(d), k) for k, d in enumerate(sets)])
    what = " + ".join(d.source for d in sets)
    if len(set(y.tolist())) < 2:
        raise ModelError(f"{what}: needs both collapsed and safe probes to train")
    # stratify on (source, label): each split keeps every dataset's share of collapses
    strata = 2 * src + y
    grid = param_grid or PARAM_GRID
    idx = np.arange(len(y))
    tr, te = train_test_split(idx, test_size=TEST_SIZE, stratify=strata, random_state=seed)
    folds = StratifiedKFold(FOLDS, shuffle=True, random_state=seed)
    search = GridSearchCV(_svc_pipeline(), grid, cv=list(folds.split(X[tr], strata[tr])), n_jobs=1)
    _fit(search, X[tr], y[tr])
    C = float(search.best_params_["svc__C"])
    gamma = search.best_params_["svc__gamma"]

    # 5-fold stratified CV of the chosen configuration, as shipped (calibrated), over all
    # the data; per source, each fold's accuracy on that source's probes in the fold
    fold_acc: list[float] = []
    per_src: list[list[float]] = [[] for _ in sets]
    cv_miss = 0
    for a, b in folds.split(X, strata):
        m = SVMDetector(_fit(_pipeline(C, gamma), X[a], y[a]))
        pred = m.predict(X[b])
        fold_acc.append(float(np.mean(pred == y[b])))
        cv_miss += int(np.sum((y[b] == 1) & (pred == 0)))
        for k in range(len(sets)):
            sel = src[b] == k
            per_src[k].append(float(np.mean(pred[sel] == y[b][sel])))

    model = _fit(_pipeline(C, gamma), X[tr], y[tr])
    det = SVMDetector(model)
    pred = det.predict(X[te])
    held = {"fraction": TEST_SIZE, "stratified": True, **_scores(y[te], pred)}
    held["per_source"] = {
        name: _scores(y[te][src[te] == k], pred[src[te] == k]) for k, name in enumerate(names)
    }
    card = {
        "model": (
            "Pipeline(StandardScaler, CalibratedClassifierCV(SVC(kernel='rbf'), "
            f"method='sigmoid', cv={CALIBRATION_FOLDS}, ensemble=False))"
        ),
        "detector": "svm",
        "features": list(FEATURE_NAMES),
        "feature_units": ["N", "m", "m", "N"],
        "classes": list(CLASSES),
        "class_labels": {"0": CLASSES[0], "1": CLASSES[1]},
        "threshold": THRESHOLD,
        "probability": f"Platt sigmoid on the SVC decision, {CALIBRATION_FOLDS}-fold out-of-fold",
        "params": {"C": C, "gamma": gamma, "kernel": "rbf"},
        "grid": {k.removeprefix("svc__"): v for k, v in grid.items()},
        "grid_cv_accuracy": round(float(search.best_score_), 6),
        "cv_accuracy": {
            "folds": FOLDS,
            "stratified": True,
            "stratified_on": "source and label",
            "on": "all datasets, whole" if len(sets) > 1 else "whole dataset",
            "mean": round(float(np.mean(fold_acc)), 6),
            "std": round(float(np.std(fold_acc)), 6),
            "per_fold": [round(a, 6) for a in fold_acc],
            "collapsed_classed_safe": cv_miss,
            "per_source": {
                name: {
                    "mean": round(float(np.mean(per_src[k])), 6),
                    "std": round(float(np.std(per_src[k])), 6),
                    "per_fold": [round(a, 6) for a in per_src[k]],
                }
                for k, name in enumerate(names)
            },
        },
        "held_out": held,
        "trained_on": f"training split ({len(tr)} of {len(y)} probes)",
        "datasets": [_dataset_entry(n, d) for n, d in zip(names, sets, strict=True)],
        "versions": versions(),
        "seed": seed,
    }
    if len(sets) == 1:
        card["dataset"] = card["datasets"][0]
    return model, card


def dataset_hashes(card: dict) -> list[str]:
    """The sha256 of every dataset a card says its model was trained on."""
    entries = card.get("datasets") or ([card["dataset"]] if "dataset" in card else [])
    return [e["sha256"] for e in entries if isinstance(e, dict) and "sha256" in e]


def _types_in(schema: Any, out: set[str]) -> set[str]:
    if isinstance(schema, dict):
        if "__class__" in schema and "__module__" in schema:
            out.add(f"{schema['__module__']}.{schema['__class__']}")
        for v in schema.values():
            _types_in(v, out)
    elif isinstance(schema, list):
        for v in schema:
            _types_in(v, out)
    return out


def file_types(path: str | Path) -> set[str]:
    """Every object type a skops file would build (read from its schema, nothing built)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            schema = json.loads(z.read("schema.json"))
    except FileNotFoundError:
        raise ModelError(f"{path}: no such model file") from None
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
        raise ModelError(f"{path}: not a skops model file ({e})") from None
    return _types_in(schema, set())


def save(model: Any, card: dict, path: str | Path) -> tuple[Path, Path]:
    """Write the model (skops) and its card (JSON beside it); both or neither."""
    import skops.io as sio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cpath = card_path_for(path)
    tmp, ctmp = path.with_name(path.name + ".tmp"), cpath.with_name(cpath.name + ".tmp")
    sio.dump(model, tmp)
    bad = sorted(file_types(tmp) - set(ALLOWED_TYPES))
    if bad:
        tmp.unlink()
        raise ModelError(f"{path}: refusing to save a model holding {bad[0]}")
    ctmp.write_text(json.dumps(card, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
    ctmp.replace(cpath)
    return path, cpath


def load(path: str | Path | None = None, threshold: float | None = None) -> SVMDetector:
    """The detector in a model file (the shipped one when `path` is None).

    Raises:
        ModelError: the file is missing or not a skops file, it holds a type outside
            `ALLOWED_TYPES` (named, with the file), or it is not the expected pipeline.
    """
    import skops.io as sio

    path = default_model_path() if path is None else Path(path)
    bad = sorted(file_types(path) - set(ALLOWED_TYPES))
    if bad:
        raise ModelError(f"{path}: refusing to load: unexpected type {bad[0]} in the model file")
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=FutureWarning)
            model = sio.load(path, trusted=list(ALLOWED_TYPES))
    except Exception as e:  # skops raises many kinds on a damaged file
        raise ModelError(f"{path}: cannot load the model: {str(e).splitlines()[0]}") from None
    _check_pipeline(path, model)
    card: dict = {}
    cpath = card_path_for(path)
    if cpath.exists():
        try:
            card = json.loads(cpath.read_text(encoding="utf-8"))
        except ValueError as e:
            raise ModelError(f"{cpath}: not valid JSON: {e}") from None
    if threshold is None:
        threshold = float(card.get("threshold", THRESHOLD))
    detector = SVMDetector(model, threshold, card)
    # which model file decided a run's probes goes into its record
    detector.model_sha256 = hashlib.sha256(path.read_bytes()).hexdigest()
    return detector


def _check_pipeline(path: Path, model: Any) -> None:
    """Refuse anything but scaling + calibrated SVC (or the earlier SVC(probability=True))."""
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    steps = getattr(model, "steps", None) if type(model) is Pipeline else None
    kinds = [type(s) for _, s in steps] if steps else []
    ok = len(kinds) == 2 and kinds[0] is StandardScaler
    last = steps[-1][1] if ok else None
    if ok and type(last) is CalibratedClassifierCV:
        inner = getattr(last, "calibrated_classifiers_", None) or []
        ok = len(inner) == 1 and type(inner[0].estimator) is SVC
        if ok and (inner[0].method != "sigmoid" or len(inner[0].calibrators) != 1):
            raise ModelError(f"{path}: the calibration must be one sigmoid")
    elif ok and type(last) is SVC:
        if not getattr(last, "probability", False):
            raise ModelError(f"{path}: an SVC model file must have probability=True")
    else:
        ok = False
    if not ok:
        raise ModelError(
            f"{path}: refusing to load: expected Pipeline(StandardScaler, "
            f"CalibratedClassifierCV(SVC)), got {type(model).__module__}."
            f"{type(model).__qualname__}"
            + (f" of {', '.join(k.__name__ for k in kinds)}" if kinds else "")
        )
    if list(model.classes_) != [0, 1]:
        raise ModelError(f"{path}: the model's classes must be [0, 1]")
    svc = svc_of(model)
    if getattr(svc, "n_features_in_", None) != len(FEATURE_NAMES):
        raise ModelError(f"{path}: the model takes {svc.n_features_in_} features, not 4")


def leave_one_material_out(
    data: Dataset, C: float, gamma: Any, seed: int = 0, threshold: float = THRESHOLD
) -> list[dict]:
    """Train on every material but one (fixed C, gamma), test on that one; one row each.

    What a left-out material does is what the detector would do on a surface it has never
    seen; each row says so in words (`verdict`). `seed` is kept for the callers: the fit
    itself is deterministic.
    """
    rows = []
    for m in sorted(set(data.materials.tolist())):
        out = data.materials == m
        if len(set(data.y[~out].tolist())) < 2:
            continue
        det = SVMDetector(_fit(_pipeline(C, gamma), data.X[~out], data.y[~out]))
        det.threshold = threshold
        pred = det.predict(data.X[out])
        y = data.y[out]
        rows.append(
            {
                "material": m,
                "probes": int(out.sum()),
                "collapsed": int(y.sum()),
                "accuracy": round(float(np.mean(pred == y)), 4),
                "collapsed_detected": int(np.sum((y == 1) & (pred == 1))),
                "collapsed_missed": int(np.sum((y == 1) & (pred == 0))),
                "safe_false_alarms": int(np.sum((y == 0) & (pred == 1))),
            }
        )
        rows[-1]["verdict"] = _verdict(rows[-1])
    return rows


def _verdict(r: dict) -> str:
    """One line on what a left-out material does (the table's last column)."""
    n, c = r["probes"], r["collapsed"]
    parts = []
    if c:
        missed = r["collapsed_missed"]
        parts.append(
            f"collapses: {c - missed} of {c} detected"
            + (f", {missed} classed SAFE" if missed else "")
        )
    if n - c:
        fa = r["safe_false_alarms"]
        parts.append(
            f"safe probes: {n - c - fa} of {n - c} classed safe"
            + (f", {fa} false alarms" if fa else "")
        )
    return "; ".join(parts)


def lomo_markdown(rows: list[dict]) -> str:
    lines = [
        "| left out | probes | collapsed | accuracy | collapses detected | missed "
        "| false alarms on safe | what it does |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['material']} | {r['probes']} | {r['collapsed']} | "
            f"{100 * r['accuracy']:.1f} % | {r['collapsed_detected']} | "
            f"{r['collapsed_missed']} | {r['safe_false_alarms']} | "
            f"{r.get('verdict') or _verdict(r)} |"
        )
    return "\n".join(lines) + "\n"


def evaluate_report(
    detector: SVMDetector, data: Dataset, out: str | Path, seed: int = 0
) -> list[Path]:
    """Confusion-matrix PNG, feature scatter PNG, leave-one-material-out table, summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pred = detector.predict(data.X)
    conf = _confusion(data.y, pred)
    cm = np.array(
        [
            [conf["true_safe_pred_safe"], conf["true_safe_pred_collapsed"]],
            [conf["true_collapsed_pred_safe"], conf["true_collapsed_pred_collapsed"]],
        ]
    )
    fig, ax = plt.subplots(figsize=(4, 3.5))
    ax.imshow(cm, cmap="Blues")
    for (a, b), v in np.ndenumerate(cm):
        ax.text(b, a, str(v), ha="center", va="center", color="black")
    ax.set_xticks([0, 1], ["safe", "collapsed"])
    ax.set_yticks([0, 1], ["safe", "collapsed"])
    ax.set_xlabel("predicted")
    ax.set_ylabel("ground truth")
    ax.set_title(f"{Path(data.source).name}: {len(data)} probes")
    fig.tight_layout()
    p_conf = out / "confusion.png"
    fig.savefig(p_conf, dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    pairs = ((0, 2), (0, 3))
    mats = sorted(set(data.materials.tolist()))
    for ax, (a, b) in zip(axes, pairs, strict=True):
        for m in mats:
            sel = data.materials == m
            ax.scatter(data.X[sel, a], data.X[sel, b], s=6, label=m, alpha=0.6)
        wrong = pred != data.y
        if wrong.any():
            ax.scatter(
                data.X[wrong, a], data.X[wrong, b], s=40, facecolors="none", edgecolors="red"
            )
        ax.set_xlabel(FEATURE_NAMES[a])
        ax.set_ylabel(FEATURE_NAMES[b])
    axes[0].legend(fontsize=7, markerscale=2)
    fig.suptitle("probe features by material (red rings: misclassified)")
    fig.tight_layout()
    p_scatter = out / "features.png"
    fig.savefig(p_scatter, dpi=100)
    plt.close(fig)

    params = detector.card.get("params", {})
    C = float(params.get("C", detector.svc.C))
    gamma = params.get("gamma", detector.svc.gamma)
    rows = leave_one_material_out(data, C, gamma, seed, detector.threshold)
    table = lomo_markdown(rows)
    p_lomo = out / "leave_one_material_out.md"
    p_lomo.write_text(table, encoding="utf-8")
    acc = float(np.mean(pred == data.y))
    trained = dataset_hashes(detector.card)
    summary = {
        "model_datasets_sha256": trained,
        "data": data.source,
        "data_sha256": data.sha256,
        "n": len(data),
        "accuracy": round(acc, 6),
        "confusion": conf,
        "threshold": detector.threshold,
        "leave_one_material_out": rows,
    }
    p_json = out / "evaluation.json"
    p_json.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    same = data.sha256 in trained
    md = [
        f"# Collapse SVM on {Path(data.source).name}",
        "",
        f"Accuracy {100 * acc:.2f} % on {len(data)} probes"
        + (" (one of the model's own datasets: includes its training split)" if same else "")
        + f"; collapses classed safe: {conf['true_collapsed_pred_safe']}, "
        f"safe classed collapsed: {conf['true_safe_pred_collapsed']}.",
        "",
        "## Leave one material out (trained on the others, C and gamma fixed)",
        "",
        table,
    ]
    p_md = out / "evaluation.md"
    p_md.write_text("\n".join(md), encoding="utf-8")
    return [p_conf, p_scatter, p_lomo, p_json, p_md]

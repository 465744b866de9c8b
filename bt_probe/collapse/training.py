"""Training the collapse SVM (paper Sec. IV-C): grid search, fit, cross-validation, the card.

`train` takes one dataset or several (the shipped model: PyBullet and kinematic probes, so
the detector works on either backend). It picks C and gamma by a seeded, stratified 5-fold
grid search on a training split, fits the pipeline there, and measures it twice: 5-fold
stratified CV on the whole data, and the confusion matrix on a held-out stratified test
split the model never saw, each overall and per source dataset. Splits are stratified on
(source, label), so every fold has each dataset's share of collapses. The result is the model
and its *card*: a JSON-able dict of everything needed to trust (or distrust) it, with every
dataset's sha256.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.collapse.dataset import Dataset
from bt_probe.collapse.features import (
    DEFAULT_FEATURE_SET,
    FEATURE_NAMES,
    FEATURE_SETS,
    FEATURE_UNITS,
    columns,
)
from bt_probe.collapse.svm import CLASSES, THRESHOLD, ModelError, SVMDetector

#: Grid searched for the RBF SVM (C, gamma); gamma "scale" is 1 / (n_features * var(X)).
PARAM_GRID = {"svc__C": [1.0, 10.0, 100.0, 1000.0], "svc__gamma": ["scale", 0.1, 1.0]}


TEST_SIZE = 0.25


FOLDS = 5


#: Folds of the out-of-fold decisions the sigmoid is fitted on (inside the training data).
CALIBRATION_FOLDS = 5


def svc_pipeline(C: float = 1.0, gamma: Any = "scale") -> Any:
    """Scaling + SVC, no probabilities: what the grid search scores (by accuracy)."""
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    return Pipeline([("scale", StandardScaler()), ("svc", SVC(C=C, gamma=gamma))])


def pipeline(C: float = 1.0, gamma: Any = "scale") -> Any:
    """The shipped form: scaling + SVC with a sigmoid on its decision value (P(collapsed))."""
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    calibrated = CalibratedClassifierCV(
        SVC(C=C, gamma=gamma), method="sigmoid", cv=CALIBRATION_FOLDS, ensemble=False
    )
    return Pipeline([("scale", StandardScaler()), ("svc", calibrated)])


def fit(model: Any, X: np.ndarray, y: np.ndarray) -> Any:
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


def confusion(y_true: np.ndarray, y_pred: np.ndarray) -> dict[str, int]:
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
    conf = confusion(y, pred)
    return {
        "n": len(y),
        "accuracy": round(float(np.mean(pred == y)), 6),
        "confusion": conf,
        "collapsed_classed_safe": conf["true_collapsed_pred_safe"],
    }


def svm_rows(data: Dataset) -> np.ndarray:
    """The rows of `data` an SVM is trained on: all but the edge probes that the give-way
    rule decides.

    A walk decides a push by the SVM and then by the rule (`probing.decide`). An edge push
    that the rule sees give way, caught by the wood at a fraction of its target force, is
    the rule's to decide. Taught to the SVM, such pushes make a push that merely levelled
    off short (the leg gave out, nothing broke) read as a collapse, where the walk calls it
    untested. Centred probes are all kept, so the SVM alone still decides whole collapses as
    the paper's does.
    """
    return ~(data.edge & (data.gave_way == 1))


def train(
    data: Dataset | Sequence[Dataset],
    seed: int = 0,
    param_grid: dict[str, list] | None = None,
    feature_set: str = DEFAULT_FEATURE_SET,
) -> tuple[Any, dict]:
    """Grid-search, fit and measure the SVM on `data` (one dataset or several), on the
    features of `feature_set` (`FEATURE_SETS`); returns (pipeline, card).

    Several datasets are trained on together; the card keeps each one's hash and its own CV
    and held-out figures. The pipeline is fitted on the training split only, so the card's
    held-out confusion is that of the shipped model on probes it never saw.
    """
    from sklearn.model_selection import GridSearchCV, StratifiedKFold, train_test_split

    sets = [data] if isinstance(data, Dataset) else list(data)
    if not sets:
        raise ModelError("no dataset to train on")
    if feature_set not in FEATURE_SETS:
        raise ModelError(f"unknown feature set {feature_set!r} (known: {', '.join(FEATURE_SETS)})")
    names = FEATURE_SETS[feature_set]
    cols = columns(names)
    sources: list[str] = []
    for d in sets:
        name = source_name(d)
        while name in sources:
            name += "+"
        sources.append(name)
    asked = [svm_rows(d) for d in sets]
    X = np.vstack([d.X[a][:, cols] for d, a in zip(sets, asked, strict=True)])
    y = np.concatenate([d.y[a] for d, a in zip(sets, asked, strict=True)])
    src = np.concatenate([np.full(int(a.sum()), k) for k, a in enumerate(asked)])
    edge = np.concatenate([d.edge[a] for d, a in zip(sets, asked, strict=True)])
    left_to_rule = sum(int((~a).sum()) for a in asked)
    what = " + ".join(d.source for d in sets)
    if len(set(y.tolist())) < 2:
        raise ModelError(f"{what}: needs both collapsed and safe probes to train")
    # stratify on (source, label): each split keeps every dataset's share of collapses
    strata = 2 * src + y
    grid = param_grid or PARAM_GRID
    idx = np.arange(len(y))
    tr, te = train_test_split(idx, test_size=TEST_SIZE, stratify=strata, random_state=seed)
    folds = StratifiedKFold(FOLDS, shuffle=True, random_state=seed)
    search = GridSearchCV(svc_pipeline(), grid, cv=list(folds.split(X[tr], strata[tr])), n_jobs=1)
    fit(search, X[tr], y[tr])
    C = float(search.best_params_["svc__C"])
    gamma = search.best_params_["svc__gamma"]

    # 5-fold stratified CV of the chosen configuration, as shipped (calibrated), over all
    # the data; per source, each fold's accuracy on that source's probes in the fold
    fold_acc: list[float] = []
    per_src: list[list[float]] = [[] for _ in sets]
    cv_miss = 0
    for a, b in folds.split(X, strata):
        m = SVMDetector(fit(pipeline(C, gamma), X[a], y[a]), features=names)
        pred = m.predict(X[b])
        fold_acc.append(float(np.mean(pred == y[b])))
        cv_miss += int(np.sum((y[b] == 1) & (pred == 0)))
        for k in range(len(sets)):
            sel = src[b] == k
            per_src[k].append(float(np.mean(pred[sel] == y[b][sel])))

    model = fit(pipeline(C, gamma), X[tr], y[tr])
    det = SVMDetector(model, features=names)
    pred = det.predict(X[te])
    held = {"fraction": TEST_SIZE, "stratified": True, **_scores(y[te], pred)}
    held["centred"] = _scores(y[te][~edge[te]], pred[~edge[te]])
    held["edge"] = _scores(y[te][edge[te]], pred[edge[te]])
    held["per_source"] = {
        name: _scores(y[te][src[te] == k], pred[src[te] == k]) for k, name in enumerate(sources)
    }
    card: dict[str, Any] = {
        "model": (
            "Pipeline(StandardScaler, CalibratedClassifierCV(SVC(kernel='rbf'), "
            f"method='sigmoid', cv={CALIBRATION_FOLDS}, ensemble=False))"
        ),
        "detector": "svm",
        "features": list(names),
        "feature_units": [FEATURE_UNITS[FEATURE_NAMES.index(n)] for n in names],
        "feature_set": feature_set,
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
                for k, name in enumerate(sources)
            },
        },
        "held_out": held,
        "trained_on": f"training split ({len(tr)} of {len(y)} probes)",
        "left_to_the_give_way_rule": {
            "probes": left_to_rule,
            "why": "edge probes the give-way rule decides (a walk asks the SVM only about "
            "what the rule lets through)",
        },
        "datasets": [_dataset_entry(n, d) for n, d in zip(sources, sets, strict=True)],
        "versions": versions(),
        "seed": seed,
    }
    if len(sets) == 1:
        card["dataset"] = card["datasets"][0]
    return model, card

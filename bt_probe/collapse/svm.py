"""The SVM collapse detector (paper Sec. IV-C) and its model file: decide, save, load.

The model is a scikit-learn Pipeline: `StandardScaler`, then an RBF `SVC` whose decision value
is turned into P(collapsed) by a sigmoid (Platt scaling) fitted on out-of-fold decisions,
`CalibratedClassifierCV(SVC(...), method="sigmoid", ensemble=False)`: one SVC fitted on all
the training data, as `SVC(probability=True)` did before scikit-learn 1.9 deprecated it (gone
in 1.11; 1.9 names this as its replacement). It works on the four probe features
(`bt_probe.collapse.features`); `bt_probe.collapse.training` makes it.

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
import warnings
import zipfile
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.collapse.features import N_FEATURES
from bt_probe.collapse.profile import Decision, ProbeProfile
from bt_probe.errors import BtProbeError
from bt_probe.files import atomic

CLASSES = ("not_collapsed", "collapsed")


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
        return self.model.predict_proba(np.asarray(features, dtype=float).reshape(-1, N_FEATURES))[
            :, self._col
        ]

    def predict(self, features: np.ndarray) -> np.ndarray:
        """1 (collapsed) or 0 for rows of features, by the same rule as `decide`."""
        return (self.probability(features) >= self.threshold).astype(int)

    def decide(self, profile: ProbeProfile) -> Decision:
        f = profile.features()
        p = float(self.probability(f)[0])
        return Decision(p >= self.threshold, tuple(float(v) for v in f), round(p, 6), self.name)


def svc_of(model: Any) -> Any:
    """The SVC of a pipeline of either form (calibrated, or the earlier SVC(probability))."""
    last = model.steps[-1][1]
    inner = getattr(last, "calibrated_classifiers_", None)
    if inner:
        return inner[0].estimator
    return getattr(last, "estimator", last)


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
    cpath = card_path_for(path)
    with atomic.replacing(path) as tmp:
        sio.dump(model, tmp)
        bad = sorted(file_types(tmp) - set(ALLOWED_TYPES))
        if bad:
            raise ModelError(f"{path}: refusing to save a model holding {bad[0]}")
        atomic.write_json(cpath, card)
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
    last = steps[-1][1] if ok and steps else None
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
    if getattr(svc, "n_features_in_", None) != N_FEATURES:
        raise ModelError(f"{path}: the model takes {svc.n_features_in_} features, not 4")


def dataset_hashes(card: dict) -> list[str]:
    """The sha256 of every dataset a card says its model was trained on."""
    entries = card.get("datasets") or ([card["dataset"]] if "dataset" in card else [])
    return [e["sha256"] for e in entries if isinstance(e, dict) and "sha256" in e]

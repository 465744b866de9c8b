"""The SVM collapse detector (paper Sec. IV-C) and its model file: decide, save, load.

The model is a scikit-learn Pipeline: `StandardScaler`, then an RBF `SVC` whose decision value
is turned into P(collapsed) by a sigmoid (Platt scaling) fitted on out-of-fold decisions,
`CalibratedClassifierCV(SVC(...), method="sigmoid", ensemble=False)`: one SVC fitted on all
the training data, as `SVC(probability=True)` did before scikit-learn 1.9 deprecated it (gone
in 1.11; 1.9 names this as its replacement). It works on one of the feature sets of
`bt_probe.collapse.features` (the paper's four, or those and `give_way`), which its card names;
`bt_probe.collapse.training` makes it.

Files: the model is a skops file (`skops.io`, never pickle); the card is JSON beside it
(`collapse_svm.skops` -> `collapse_svm.card.json`). `load` reads the file's schema first and
refuses any object type outside `ALLOWED_TYPES` (a `ModelError` naming the file and the
type) before skops builds anything, then loads with `trusted=` the same explicit list, and
checks the pipeline is the one expected (a model file of the earlier
`Pipeline(StandardScaler, SVC(probability=True))` form still loads while scikit-learn has it).

`SVMDetector.decide(profile) -> Decision` is the detector interface ProbeStep takes.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import warnings
import zipfile
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.collapse.features import FEATURE_NAMES, PAPER_FEATURES, columns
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

    def __init__(
        self,
        model: Any,
        threshold: float = THRESHOLD,
        card: dict | None = None,
        *,
        loader: Callable[[], Any] | None = None,
        one_probe: _OneProbe | None = None,
        features: tuple[str, ...] | None = None,
    ) -> None:
        """`model` is the fitted pipeline; or None with `loader` to load it when first needed
        and `one_probe`, the decision's arithmetic from the model card, to decide before.
        `features` are the names of the features the model takes (default: the card's, else
        as many of `FEATURE_NAMES` as the model takes, else the paper's four)."""
        self._model = model
        self._loader = loader
        self.threshold = threshold
        self.card = card or {}
        #: the features the model takes, in its order
        self.features = features or feature_names_of(self.card, model)
        self._cols = columns(self.features)
        self.model_sha256: str | None = None
        if one_probe is not None:
            self._fast = one_probe

    @property
    def model(self) -> Any:
        """The fitted scikit-learn pipeline (loaded from its file on first use)."""
        if self._model is None:
            if self._loader is None:
                raise ModelError("the detector has no model")
            self._model = self._loader()
        return self._model

    @property
    def _col(self) -> int:
        return int(list(self.model.classes_).index(1))

    @property
    def svc(self) -> Any:
        """The fitted SVC inside the pipeline (C, gamma, support vectors)."""
        return svc_of(self.model)

    def probability(self, features: np.ndarray) -> np.ndarray:
        """P(collapsed) for rows of the model's features (n x len(self.features))."""
        rows = np.asarray(features, dtype=float).reshape(-1, len(self.features))
        return self.model.predict_proba(rows)[:, self._col]

    def select(self, every: np.ndarray) -> np.ndarray:
        """The model's features out of rows of every feature (`FEATURE_NAMES` order: a
        dataset's X, a record's features)."""
        return np.asarray(every, dtype=float).reshape(-1, len(FEATURE_NAMES))[:, self._cols]

    def predict(self, features: np.ndarray) -> np.ndarray:
        """1 (collapsed) or 0 for rows of features, by the same rule as `decide`."""
        return (self.probability(features) >= self.threshold).astype(int)

    def decide(self, profile: ProbeProfile) -> Decision:
        every = profile.features()
        f = every[self._cols]
        fast = self._fast
        p = fast.probability(f) if fast is not None else float(self.probability(f)[0])
        return Decision(p >= self.threshold, tuple(float(v) for v in every), round(p, 6), self.name)

    @functools.cached_property
    def _fast(self) -> _OneProbe | None:
        """The pipeline's arithmetic for one probe, where the model has the shipped form."""
        return _OneProbe.of(self.model)

    @property
    def one_probe(self) -> _OneProbe | None:
        """What decides a single probe (None: scikit-learn's predict_proba does)."""
        return self._fast


class _OneProbe:
    """P(collapsed) of one probe from the fitted pipeline's numbers, without scikit-learn's
    per-call checks (which cost a millisecond a probe): scale, the RBF kernel against each
    support vector (its squared distance written as libsvm writes it), the decision value,
    the sigmoid. The same arithmetic as `predict_proba`, to rounding (checked against it on
    every shipped probe, `tests/test_collapse_svm.py`)."""

    def __init__(
        self,
        mean: np.ndarray,
        scale: np.ndarray,
        support_vectors: np.ndarray,
        dual_coef: np.ndarray,
        intercept: float,
        gamma: float,
        a: float,
        b: float,
    ) -> None:
        self.mean, self.scale = mean, scale
        self.sv = np.asarray(support_vectors, dtype=float)
        self.sv_sq = np.einsum("ij,ij->i", self.sv, self.sv)
        self.coef = np.asarray(dual_coef, dtype=float)
        self.intercept = intercept
        self.gamma = gamma
        self.a, self.b = a, b

    #: The keys of the model card's "decision" block, and what each holds.
    CARD_KEYS = (
        "form",
        "model_sha256",
        "mean",
        "scale",
        "support_vectors",
        "dual_coef",
        "intercept",
        "gamma",
        "sigmoid_a",
        "sigmoid_b",
    )
    FORM = "standard-scaler rbf-svc sigmoid"

    def to_card(self, model_sha256: str) -> dict[str, Any]:
        """The numbers of this decision for the model card, tied to the model file by hash."""
        return {
            "form": self.FORM,
            "model_sha256": model_sha256,
            "mean": self.mean.tolist(),
            "scale": self.scale.tolist(),
            "support_vectors": self.sv.tolist(),
            "dual_coef": self.coef.tolist(),
            "intercept": self.intercept,
            "gamma": self.gamma,
            "sigmoid_a": self.a,
            "sigmoid_b": self.b,
        }

    @classmethod
    def from_card(
        cls, block: Any, model_sha256: str, where: Path, n_features: int
    ) -> _OneProbe | None:
        """The decision a card describes, if it describes the model file with that hash (None
        for another file, e.g. a card left beside a retrained model); ModelError naming the
        card and key when the block is malformed."""
        if not isinstance(block, dict) or block.get("model_sha256") != model_sha256:
            return None

        def numbers(key: str, shape: tuple[int, ...]) -> np.ndarray:
            try:
                a = np.asarray(block[key], dtype=float)
            except (KeyError, TypeError, ValueError):
                raise ModelError(f"{where}: decision.{key}: missing or not numbers") from None
            if a.shape[1:] != shape[1:] or (shape and shape[0] >= 0 and a.shape != shape):
                raise ModelError(f"{where}: decision.{key}: shape {a.shape}, expected {shape}")
            if not np.isfinite(a).all():
                raise ModelError(f"{where}: decision.{key}: not finite")
            return a

        if block.get("form") != cls.FORM:
            raise ModelError(f"{where}: decision.form: expected {cls.FORM!r}")
        sv = numbers("support_vectors", (-1, n_features))
        return cls(
            numbers("mean", (n_features,)),
            numbers("scale", (n_features,)),
            sv,
            numbers("dual_coef", (len(sv),)),
            float(numbers("intercept", ())),
            float(numbers("gamma", ())),
            float(numbers("sigmoid_a", ())),
            float(numbers("sigmoid_b", ())),
        )

    @classmethod
    def of(cls, model: Any) -> _OneProbe | None:
        """For scaling + a calibrated RBF SVC with one sigmoid; None for any other form."""
        try:
            scaler, last = model.steps[0][1], model.steps[-1][1]
            (inner,) = last.calibrated_classifiers_
            (sigmoid,) = inner.calibrators
            svc = inner.estimator
            if svc.kernel != "rbf" or list(svc.classes_) != [0, 1]:
                return None
            return cls(
                np.asarray(scaler.mean_, dtype=float),
                np.asarray(scaler.scale_, dtype=float),
                np.asarray(svc.support_vectors_, dtype=float),
                np.asarray(svc.dual_coef_, dtype=float)[0],
                float(svc.intercept_[0]),
                float(svc._gamma),
                float(sigmoid.a_),
                float(sigmoid.b_),
            )
        except (AttributeError, TypeError, ValueError):
            return None

    def probability(self, features: np.ndarray) -> float:
        z = (np.asarray(features, dtype=float) - self.mean) / self.scale
        d2 = self.sv_sq + float(z @ z) - 2.0 * (self.sv @ z)
        value = float(self.coef @ np.exp(-self.gamma * d2)) + self.intercept
        return float(1.0 / (1.0 + math.exp(self.a * value + self.b)))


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
        atomic.write_json(
            cpath, with_decision(card, model, hashlib.sha256(tmp.read_bytes()).hexdigest())
        )
    return path, cpath


def with_decision(card: dict, model: Any, model_sha256: str) -> dict:
    """`card` with the one-probe decision's numbers (`_OneProbe`), tied to the model file by
    its sha256: a walk decides probes from them without importing scikit-learn and skops."""
    one = _OneProbe.of(model)
    out = {k: v for k, v in card.items() if k != "decision"}
    if one is not None:
        out["decision"] = one.to_card(model_sha256)
    return out


def load(path: str | Path | None = None, threshold: float | None = None) -> SVMDetector:
    """The detector in a model file (the shipped one when `path` is None).

    When the card beside the file holds the decision's numbers for this very file (same
    sha256), probes are decided from them and the model itself is loaded only when asked for
    (`SVMDetector.model`: batch probabilities, training reports); a walk then needs neither
    scikit-learn nor skops. Otherwise the model is loaded now.

    Raises:
        ModelError: the file is missing or not a skops file, it holds a type outside
            `ALLOWED_TYPES` (named, with the file), or it is not the expected pipeline; the
            card is not JSON, or its decision block is malformed.
    """
    path = default_model_path() if path is None else Path(path)
    try:
        sha = hashlib.sha256(path.read_bytes()).hexdigest()
    except FileNotFoundError:
        raise ModelError(f"{path}: no such model file") from None
    except OSError as e:
        raise ModelError(f"{path}: cannot read the model file: {e.strerror or e}") from None
    card: dict = {}
    cpath = card_path_for(path)
    if cpath.exists():
        try:
            card = json.loads(cpath.read_text(encoding="utf-8"))
        except ValueError as e:
            raise ModelError(f"{cpath}: not valid JSON: {e}") from None
        if not isinstance(card, dict):
            raise ModelError(f"{cpath}: not a model card (a JSON object)")
    if threshold is None:
        threshold = float(card.get("threshold", THRESHOLD))
    try:
        names = feature_names_of(card, None) if card else None
    except ModelError as e:
        raise ModelError(f"{cpath}: {e}") from None
    one = _OneProbe.from_card(card.get("decision"), sha, cpath, len(names)) if names else None
    if one is not None:
        detector = SVMDetector(
            None, threshold, card, loader=lambda: _load_model(path, names), one_probe=one
        )
    else:
        detector = SVMDetector(_load_model(path, names), threshold, card)
    # which model file decided a run's probes goes into its record
    detector.model_sha256 = sha
    return detector


def feature_names_of(card: dict, model: Any) -> tuple[str, ...]:
    """The features a model takes: its card's "features", else as many of `FEATURE_NAMES`
    as the fitted model takes (the sets are prefixes of it), else the paper's four.

    Raises:
        ModelError: the card names a feature that does not exist.
    """
    named = card.get("features")
    if named is not None:
        if not isinstance(named, list) or not all(isinstance(n, str) for n in named):
            raise ModelError("features: not a list of feature names")
        try:
            columns(named)
        except ValueError as e:
            raise ModelError(f"features: {e}") from None
        return tuple(named)
    n = getattr(model, "n_features_in_", None)
    return (
        FEATURE_NAMES[:n] if isinstance(n, int) and 0 < n <= len(FEATURE_NAMES) else PAPER_FEATURES
    )


def _load_model(path: Path, features: tuple[str, ...] | None = None) -> Any:
    """The pipeline in a skops file: its types checked before anything is built; it must
    take `features` (None: any number of them)."""
    import skops.io as sio

    bad = sorted(file_types(path) - set(ALLOWED_TYPES))
    if bad:
        raise ModelError(f"{path}: refusing to load: unexpected type {bad[0]} in the model file")
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=FutureWarning)
            model = sio.load(path, trusted=list(ALLOWED_TYPES))
    except Exception as e:  # skops raises many kinds on a damaged file
        raise ModelError(f"{path}: cannot load the model: {str(e).splitlines()[0]}") from None
    _check_pipeline(path, model, None if features is None else len(features))
    return model


def _check_pipeline(path: Path, model: Any, n_features: int | None = None) -> None:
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
    n = getattr(svc, "n_features_in_", None)
    if n_features is not None and n != n_features:
        raise ModelError(f"{path}: the model takes {n} features, its card names {n_features}")
    if n_features is None and not (isinstance(n, int) and 0 < n <= len(FEATURE_NAMES)):
        raise ModelError(f"{path}: the model takes {n} features, not 4 or {len(FEATURE_NAMES)}")


def dataset_hashes(card: dict) -> list[str]:
    """The sha256 of every dataset a card says its model was trained on."""
    entries = card.get("datasets") or ([card["dataset"]] if "dataset" in card else [])
    return [e["sha256"] for e in entries if isinstance(e, dict) and "sha256" in e]

"""Evaluating a collapse detector on a dataset: confusion matrix, feature scatter, and the
leave-one-material-out table (what the detector does on a surface it has never seen), each
also for the dataset's edge probes alone (partial support: the foot across a region's edge).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.collapse.dataset import Dataset
from bt_probe.collapse.features import FEATURE_NAMES, PAPER_FEATURES, columns
from bt_probe.collapse.svm import THRESHOLD, SVMDetector, dataset_hashes
from bt_probe.collapse.training import confusion, fit, pipeline, svm_rows
from bt_probe.files import atomic


def leave_one_material_out(
    data: Dataset,
    C: float,
    gamma: Any,
    seed: int = 0,
    threshold: float = THRESHOLD,
    features: tuple[str, ...] = PAPER_FEATURES,
) -> list[dict]:
    """Train on every material but one (fixed C, gamma, the given features; the rows
    `training.svm_rows` keeps), test on all of that one; one row each, with the left-out
    material's edge probes counted apart, and the SVM with the give-way rule beside it.

    What a left-out material does is what the detector would do on a surface it has never
    seen; each row says so in words (`verdict`). `seed` is kept for the callers: the fit
    itself is deterministic.
    """
    X = data.X[:, columns(features)]
    edge = data.edge
    asked = svm_rows(data)
    rows = []
    for m in sorted(set(data.materials.tolist())):
        out = data.materials == m
        train = ~out & asked
        if len(set(data.y[train].tolist())) < 2:
            continue
        det = SVMDetector(fit(pipeline(C, gamma), X[train], data.y[train]), features=features)
        det.threshold = threshold
        pred = det.predict(X[out])
        y = data.y[out]
        row = {"material": m, **_counts(y, pred)}
        on_edge = edge[out]
        row["edge"] = _counts(y[on_edge], pred[on_edge])
        row["centred"] = _counts(y[~on_edge], pred[~on_edge])
        walk = pred | data.gave_way[out]  # as a walk decides: the SVM, or the rule
        row["with_rule"] = _counts(y, walk)
        row["edge_with_rule"] = _counts(y[on_edge], walk[on_edge])
        row["verdict"] = _verdict(row)
        rows.append(row)
    return rows


def _brief(c: dict[str, Any]) -> str:
    """ "99.3 %, 2, 0": accuracy, collapses missed, false alarms."""
    return f"{100 * c['accuracy']:.1f} %, {c['collapsed_missed']}, {c['safe_false_alarms']}"


def _counts(y: np.ndarray, pred: np.ndarray) -> dict[str, Any]:
    """Probes, collapses, accuracy, and what became of the collapses and the safe probes."""
    return {
        "probes": len(y),
        "collapsed": int(y.sum()),
        "accuracy": round(float(np.mean(pred == y)), 4) if len(y) else 1.0,
        "collapsed_detected": int(np.sum((y == 1) & (pred == 1))),
        "collapsed_missed": int(np.sum((y == 1) & (pred == 0))),
        "safe_false_alarms": int(np.sum((y == 0) & (pred == 1))),
    }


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
        "| left out | probes | collapsed | accuracy (centred probes) | collapses detected | missed "
        "| false alarms on safe | edge probes: accuracy, missed, false alarms "
        "| with the give-way rule: accuracy, missed, false alarms (edge probes) | what it does |",
        "|---|---:|---:|---:|---:|---:|---:|---|---|---|",
    ]
    for r in rows:
        e = r.get("edge") or {"probes": 0}
        on_edge = f"{e['probes']}: {_brief(e)}" if e["probes"] else "none"
        centred = f" ({100 * r['centred']['accuracy']:.1f} %)" if "centred" in r else ""
        w, we = r.get("with_rule"), r.get("edge_with_rule")
        with_rule = (
            f"{_brief(w)} ({we['collapsed_missed']}, {we['safe_false_alarms']})" if w and we else ""
        )
        lines.append(
            f"| {r['material']} | {r['probes']} | {r['collapsed']} | "
            f"{100 * r['accuracy']:.1f} %{centred} | {r['collapsed_detected']} | "
            f"{r['collapsed_missed']} | {r['safe_false_alarms']} | "
            f"{on_edge} | {with_rule} | "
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
    pred = detector.predict(detector.select(data.X))
    conf = confusion(data.y, pred)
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
    with atomic.replacing(p_conf, ".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    pairs = ((0, 2), (0, 3), (0, 4))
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
    with atomic.replacing(p_scatter, ".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)

    params = detector.card.get("params", {})
    C = float(params.get("C", detector.svc.C))
    gamma = params.get("gamma", detector.svc.gamma)
    rows = leave_one_material_out(data, C, gamma, seed, detector.threshold, detector.features)
    table = lomo_markdown(rows)
    p_lomo = out / "leave_one_material_out.md"
    atomic.write_text(p_lomo, table)
    acc = float(np.mean(pred == data.y))
    edge = data.edge
    on_edge = _counts(data.y[edge], pred[edge])
    walk = pred | data.gave_way
    with_rule = {"all": _counts(data.y, walk), "edge": _counts(data.y[edge], walk[edge])}
    trained = dataset_hashes(detector.card)
    summary = {
        "model_datasets_sha256": trained,
        "data": data.source,
        "data_sha256": data.sha256,
        "n": len(data),
        "accuracy": round(acc, 6),
        "confusion": conf,
        "threshold": detector.threshold,
        "features": list(detector.features),
        "edge_probes": on_edge,
        "with_give_way_rule": with_rule,
        "leave_one_material_out": rows,
    }
    p_json = out / "evaluation.json"
    atomic.write_json(p_json, summary)
    same = data.sha256 in trained
    md = [
        f"# Collapse SVM on {Path(data.source).name}",
        "",
        f"Accuracy {100 * acc:.2f} % on {len(data)} probes"
        + (" (one of the model's own datasets: includes its training split)" if same else "")
        + f"; collapses classed safe: {conf['true_collapsed_pred_safe']}, "
        f"safe classed collapsed: {conf['true_safe_pred_collapsed']}.",
        "",
        f"Features: {', '.join(detector.features)}. "
        + (
            f"Edge probes (the foot across a region's edge): {on_edge['probes']}, accuracy "
            f"{100 * on_edge['accuracy']:.2f} %, {on_edge['collapsed_missed']} of "
            f"{on_edge['collapsed']} collapses classed safe, {on_edge['safe_false_alarms']} "
            "safe classed collapsed."
            if on_edge["probes"]
            else "No edge probes in this dataset."
        ),
        "",
        "With the give-way rule (`bt_probe.collapse.give_way`, on each probe as sensed, its "
        "noise declared), as a walk decides: accuracy "
        f"{100 * with_rule['all']['accuracy']:.2f} %, "
        f"{with_rule['all']['collapsed_missed']} collapses classed safe, "
        f"{with_rule['all']['safe_false_alarms']} safe classed collapsed; on the edge probes "
        f"{with_rule['edge']['collapsed_missed']} and {with_rule['edge']['safe_false_alarms']}.",
        "",
        "## Leave one material out (trained on the others, C and gamma fixed)",
        "",
        table,
    ]
    p_md = out / "evaluation.md"
    atomic.write_text(p_md, "\n".join(md))
    return [p_conf, p_scatter, p_lomo, p_json, p_md]

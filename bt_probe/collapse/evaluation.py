"""Evaluating a collapse detector on a dataset: confusion matrix, feature scatter, and the
leave-one-material-out table (what the detector does on a surface it has never seen).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.collapse.dataset import Dataset
from bt_probe.collapse.features import FEATURE_NAMES
from bt_probe.collapse.svm import THRESHOLD, SVMDetector, dataset_hashes
from bt_probe.collapse.training import confusion, fit, pipeline
from bt_probe.files import atomic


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
        det = SVMDetector(fit(pipeline(C, gamma), data.X[~out], data.y[~out]))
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
    with atomic.replacing(p_scatter, ".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)

    params = detector.card.get("params", {})
    C = float(params.get("C", detector.svc.C))
    gamma = params.get("gamma", detector.svc.gamma)
    rows = leave_one_material_out(data, C, gamma, seed, detector.threshold)
    table = lomo_markdown(rows)
    p_lomo = out / "leave_one_material_out.md"
    atomic.write_text(p_lomo, table)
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
        "## Leave one material out (trained on the others, C and gamma fixed)",
        "",
        table,
    ]
    p_md = out / "evaluation.md"
    atomic.write_text(p_md, "\n".join(md))
    return [p_conf, p_scatter, p_lomo, p_json, p_md]

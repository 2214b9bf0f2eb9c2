"""Learning curves of a study's learned units: every trained candidate's CSV rows and a plot of the chosen ones.

A unit record of a learned method carries ``curves`` (:meth:`baselines.drl.DRL.learning_curves`): per
trained candidate its pinch point, whether it was chosen, and its mean training return (= score) per
TRPO iteration.
"""

from __future__ import annotations

import numpy as np

from benchmark.core.atomic_io import figure_bytes

CURVES_FILE = "learning_curves.csv.gz"  # gzip: every candidate's curve is 3-4 MB of CSV for a 30-candidate table
LEGACY_CURVES_FILE = "learning_curves.csv"  # what earlier versions wrote uncompressed: replaced when rewritten
CURVE_COLUMNS = ["shape", "method", "train_seed", "segment", "candidate", "pinch_x", "pinch_y", "chosen", "iteration",
                 "mean_return"]


def curve_rows(units: list[dict]) -> list[dict]:
    """One row per (unit, trained candidate, iteration)."""
    rows = []
    for unit in units:
        for c in unit.get("curves", []):
            for i, value in enumerate(c["curve"]):
                rows.append({"shape": unit["shape"], "method": unit["method"], "train_seed": unit.get("train_seed", 0),
                             "segment": "" if c.get("segment") is None else c["segment"], "candidate": c["candidate"],
                             "pinch_x": c["pinch_x"], "pinch_y": c["pinch_y"], "chosen": int(bool(c["chosen"])),
                             "iteration": i + 1, "mean_return": value})
    return rows


def plot_chosen(units: list[dict], title: str) -> bytes | None:
    """Per learned method, the learning curve of each chosen policy (one line per contour and training seed)
    and their median, as the improvement of the return over the policy's first iteration. PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = sorted({u["method"] for u in units if u.get("curves")})
    if not methods:
        return None
    fig, axes = plt.subplots(1, len(methods), figsize=(6 * len(methods), 4.2), squeeze=False)
    for ax, method in zip(axes[0], methods):
        curves = [np.asarray(c["curve"]) for u in units if u["method"] == method
                  for c in u.get("curves", []) if c["chosen"] and len(c["curve"])]
        for curve in curves:
            ax.plot(np.arange(1, len(curve) + 1), curve - curve[0], color="C0", alpha=0.25, lw=0.8)
        length = min(len(c) for c in curves)
        median = np.median([c[:length] - c[0] for c in curves], axis=0)
        ax.plot(np.arange(1, length + 1), median, color="k", lw=2, label=f"median of {len(curves)}")
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_title(f"{method}: chosen policies")
        ax.set_xlabel("TRPO iteration")
        ax.set_ylabel("mean return - first iteration's (grid score)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return figure_bytes(fig, dpi=100)

"""PNG plots of a campaign (matplotlib, Agg): ``success.png`` (success rate with 95% Wilson intervals
by region shape and by number of transfers) and ``margins.png`` (the distribution over runs of each
constraint's worst signed value, mm or mrad, with the -1 mm line)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from core.campaign.summary import VIOLATION  # noqa: E402
from core.execution.trace import unit_of  # noqa: E402


def _bars(ax, groups: dict, title: str, xlabel: str) -> None:
    keys = list(groups)
    rates = np.array([100 * (g["rate"] or 0.0) for g in groups.values()])
    lo = np.array([100 * g["ci95"][0] for g in groups.values()])
    hi = np.array([100 * g["ci95"][1] for g in groups.values()])
    x = np.arange(len(keys))
    ax.bar(x, rates, color="#4c8bd6")
    # clipped: at 100% (or 0%) the interval's end can round to just inside the rate
    ax.errorbar(x, rates, yerr=[np.clip(rates - lo, 0.0, None), np.clip(hi - rates, 0.0, None)], fmt="none",
                ecolor="black", capsize=4)
    for xi, g in zip(x, groups.values()):
        ax.text(xi, 2, f"{g['successes']}/{g['runs']}", ha="center", va="bottom", fontsize=8, color="white")
    ax.set_xticks(x, [str(k) for k in keys])
    ax.set_ylim(0, 105)
    ax.set_ylabel("success (%)")
    ax.set_xlabel(xlabel)
    ax.set_title(title)


def success_figure(summary: dict, out: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    _bars(axes[0], summary["by_shape"], "by region shape", "region shape")
    _bars(axes[1], summary["by_transfers"], "by number of transfers", "transfers")
    fig.suptitle(f"{summary['runs']} runs: success with 95% Wilson intervals")
    path = out / "success.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def margins_figure(rows: list[dict], out: Path) -> Path:
    names = sorted({n for r in rows for n in (r.get("min_signed_distance") or {})})
    data = [[1000 * r["min_signed_distance"][n] for r in rows if n in (r.get("min_signed_distance") or {})] for n in names]
    fig, ax = plt.subplots(figsize=(9, 0.35 * max(4, len(names)) + 1.2), constrained_layout=True)
    if names:
        ax.boxplot(data, orientation="horizontal", whis=(0, 100), widths=0.6)
        ax.set_yticks(np.arange(1, len(names) + 1), [f"{n} ({'mrad' if unit_of(n) == 'rad' else 'mm'})" for n in names])
        ax.set_xscale("symlog", linthresh=1.0)
    ax.axvline(-1000 * VIOLATION, color="red", linestyle="--", linewidth=1, label="-1 mm / -1 mrad")
    ax.axvline(0, color="black", linewidth=0.8)
    ax.set_xlabel("worst signed value in a run (mm or mrad; symlog axis)")
    ax.set_title(f"Worst constraint margins over {len(rows)} runs (box: quartiles, whiskers: min-max)")
    ax.legend(loc="lower right", fontsize=8)
    path = out / "margins.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(summary: dict, rows: list[dict], out: Path) -> list[Path]:
    return [success_figure(summary, out), margins_figure(rows, out)]

"""Learning curve (success rate and return vs env steps) from SB3 monitor CSVs, as a PNG."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
import numpy.typing as npt

from planners.atomic import atomic_path
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


def read_monitors(folder: Path) -> FloatArray:
    """Episodes of every ``*.monitor.csv`` in ``folder`` and below, merged in wall-time order.

    A row's time is its file's ``t_start`` plus its ``t``, so the files of a resumed run
    (``monitor/resumed_<steps>/``, :func:`training.train.make_env`) follow the first ones.

    Returns:
        ``(E, 4)`` float64: cumulative env steps at the episode end (over all envs),
        return, length, success (0/1, NaN when not logged).

    Raises:
        InvalidParameterError: No monitor file in ``folder``.
    """
    files = sorted(folder.rglob("*.monitor.csv"))
    if not files:
        raise InvalidParameterError(f"no *.monitor.csv in {str(folder)!r}; train first")
    rows: list[tuple[float, float, float, float]] = []
    for path in files:
        with open(path, encoding="utf-8") as f:
            header = json.loads(next(f)[1:])  # '#{"t_start": ...}'
            t0 = float(header.get("t_start", 0.0))
            for r in csv.DictReader(f):
                ok = r.get("is_success")
                succ = float(ok in ("True", "1", "1.0")) if ok not in (None, "") else np.nan
                rows.append((t0 + float(r["t"]), float(r["r"]), float(r["l"]), succ))
    if not rows:
        return np.zeros((0, 4))
    a = np.array(sorted(rows))
    return np.column_stack([np.cumsum(a[:, 2]), a[:, 1], a[:, 2], a[:, 3]])


def rolling_mean(x: FloatArray, window: int) -> FloatArray:
    """Trailing mean over up to ``window`` samples, ``(N,)`` like ``x``."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def plot_learning_curve(
    folder: Path,
    out: Path,
    title: str = "",
    window: int = 50,
    baseline: float | None = None,
    baseline_label: str = "scripted push",
) -> Path:
    """Draw the rolling success rate and return of the monitor logs in ``folder`` to ``out``.

    Args:
        folder: Folder of the monitor CSVs.
        out: PNG path (written atomically).
        title: Figure title.
        window: Episodes of the rolling mean.
        baseline: Optional success rate drawn as a dashed line (e.g. the scripted push).
        baseline_label: Legend of the baseline line.

    Returns:
        ``out``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = read_monitors(folder)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    if len(ep):
        steps = ep[:, 0]
        if not np.isnan(ep[:, 3]).all():
            ax1.plot(steps, rolling_mean(np.nan_to_num(ep[:, 3]), window), color="tab:blue")
        ax2.plot(steps, rolling_mean(ep[:, 1], window), color="tab:orange")
    if baseline is not None:
        ax1.axhline(baseline, ls="--", color="gray", label=baseline_label)
        ax1.legend(loc="lower right")
    ax1.set(xlabel="env steps", ylabel=f"success rate (last {window} episodes)", ylim=(0, 1))
    ax2.set(xlabel="env steps", ylabel=f"episode return (last {window})")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle(title or "learning curve (training episodes)")
    fig.tight_layout()
    try:
        with atomic_path(out, suffix=".png") as tmp:
            fig.savefig(tmp, format="png", dpi=110)
    finally:
        plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m training.plot_curve RUN_DIR/monitor OUT.png [--baseline 0.46]``."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("monitor_dir", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--title", default="")
    p.add_argument("--window", type=int, default=50)
    p.add_argument("--baseline", type=float, default=None)
    p.add_argument("--baseline-label", default="scripted push")
    a = p.parse_args(argv)
    plot_learning_curve(a.monitor_dir, a.out, a.title, a.window, a.baseline, a.baseline_label)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

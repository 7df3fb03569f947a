"""Figures shared by the studies: measured against predicted as time series, scatter and Bland-Altman."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def comparison_figure(measured: pd.Series, predicted: pd.Series, *, title: str, quantity: str,
                      unit: str, path, measured_label: str = "measured (BAS)",
                      predicted_label: str = "model") -> Path:
    """Three panels: the two series in time, predicted against measured, and Bland-Altman
    (difference against mean, with the mean difference and its 95 % limits of agreement).

    Parameters
    ----------
    measured, predicted : Series
        The same index; NaN pairs are left out of scatter and Bland-Altman.
    quantity, unit : str
        Axis label parts, e.g. ``"return-air temperature"``, ``"C"``.
    """
    path = Path(path)
    m = measured.astype(float)
    p = predicted.reindex(m.index).astype(float)
    ok = np.isfinite(m.to_numpy()) & np.isfinite(p.to_numpy())
    fig = plt.figure(figsize=(14, 4.2), constrained_layout=True)
    gs = fig.add_gridspec(1, 4)
    ax_t = fig.add_subplot(gs[0, :2])
    ax_s = fig.add_subplot(gs[0, 2])
    ax_b = fig.add_subplot(gs[0, 3])
    idx = m.index.tz_localize(None) if getattr(m.index, "tz", None) is not None else m.index
    ax_t.plot(idx, m.to_numpy(), lw=0.8, label=measured_label, color="0.3")
    ax_t.plot(idx, p.to_numpy(), lw=0.9, label=predicted_label, color="tab:red")
    ax_t.set_ylabel(f"{quantity} [{unit}]")
    ax_t.set_xlabel("local time (Asia/Seoul)")
    ax_t.legend(loc="upper left", fontsize=8)
    ax_t.grid(alpha=0.3)
    mv, pv = m.to_numpy()[ok], p.to_numpy()[ok]
    if mv.size:
        lo, hi = float(min(mv.min(), pv.min())), float(max(mv.max(), pv.max()))
        ax_s.scatter(mv, pv, s=4, alpha=0.4, color="tab:blue")
        ax_s.plot([lo, hi], [lo, hi], color="k", lw=0.8, label="y = x")
        ax_s.legend(loc="upper left", fontsize=8)
        mean = 0.5 * (mv + pv)
        diff = pv - mv
        bias, sd = float(diff.mean()), float(diff.std(ddof=1)) if diff.size > 1 else 0.0
        ax_b.scatter(mean, diff, s=4, alpha=0.4, color="tab:blue")
        for y, style, lab in ((bias, "-", f"mean {bias:+.2f}"), (bias + 1.96 * sd, "--", f"+1.96 SD {bias + 1.96 * sd:+.2f}"),
                              (bias - 1.96 * sd, "--", f"-1.96 SD {bias - 1.96 * sd:+.2f}")):
            ax_b.axhline(y, color="k", ls=style, lw=0.8, label=lab)
        ax_b.legend(loc="upper left", fontsize=7)
    ax_s.set_xlabel(f"{measured_label} [{unit}]")
    ax_s.set_ylabel(f"{predicted_label} [{unit}]")
    ax_s.grid(alpha=0.3)
    ax_b.set_xlabel(f"mean of the two [{unit}]")
    ax_b.set_ylabel(f"model - measured [{unit}]")
    ax_b.grid(alpha=0.3)
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

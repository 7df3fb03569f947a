"""Figures shared by the studies: measured against predicted as time series, scatter and Bland-Altman."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.dates import AutoDateLocator, ConciseDateFormatter  # noqa: E402

GAP_STEPS = 1.5
"""A time series' line is broken where two samples lie more than this many typical steps apart [-] (nights and
weekends left out of an operating-steps series are not drawn as data)."""

FEW_POINTS = 60
"""Series with at most this many samples are drawn with markers [-] (one point per day)."""

UNIT_LABELS = {"C": "°C", "K": "K"}
"""Unit spellings shown on the axes for the short forms the callers pass."""


def _with_gaps(index: pd.DatetimeIndex, *values: np.ndarray):
    """``index`` and ``values`` with a NaN row inserted in every gap longer than :data:`GAP_STEPS` typical steps,
    so a line is not drawn across time without data."""
    if len(index) < 3:
        return (index, *values)
    dt = (index[1:] - index[:-1]).total_seconds().to_numpy()
    typical = float(np.median(dt[dt > 0])) if (dt > 0).any() else 0.0
    breaks = np.flatnonzero(dt > GAP_STEPS * typical) if typical > 0 else np.array([], int)
    if not breaks.size:
        return (index, *values)
    mid = index[breaks] + (index[breaks + 1] - index[breaks]) / 2
    joined = index.append(mid)
    order = np.argsort(joined.asi8, kind="stable")
    return (joined[order], *(np.concatenate([v, np.full(breaks.size, np.nan)])[order] for v in values))


def _legend_above(ax, ncol: int = 3) -> None:
    """The legend in a row above the axes: never over the data."""
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=ncol, fontsize=8, frameon=False,
              borderaxespad=0.0, handlelength=1.6, columnspacing=1.0)


def _empty(ax, what: str) -> None:
    ax.set_axis_off()
    ax.text(0.5, 0.5, what, ha="center", va="center", transform=ax.transAxes, fontsize=9, color="0.3", wrap=True)


def comparison_figure(measured: pd.Series, predicted: pd.Series, *, title: str, quantity: str,
                      unit: str, path, measured_label: str = "measured (BAS)",
                      predicted_label: str = "model") -> Path:
    """Three panels: the two series in time, predicted against measured, and Bland-Altman
    (difference against mean, with the mean difference and its 95 % limits of agreement).

    Lines are broken over gaps in the index (nights and weekends of an operating-steps series); a short series
    (a point per day) gets markers; legends sit above their axes; a panel without data says so instead of
    showing an empty range; the time axis is in the index's own (local) time zone.

    Parameters
    ----------
    measured, predicted : Series
        The same index; NaN pairs are left out of scatter and Bland-Altman.
    quantity, unit : str
        Axis label parts, e.g. ``"return-air temperature"``, ``"C"`` (shown as °C).
    """
    path = Path(path)
    unit = UNIT_LABELS.get(unit, unit)
    m = measured.astype(float)
    p = predicted.reindex(m.index).astype(float)
    ok = np.isfinite(m.to_numpy()) & np.isfinite(p.to_numpy())
    fig = plt.figure(figsize=(14, 4.4), constrained_layout=True)
    gs = fig.add_gridspec(1, 4)
    ax_t = fig.add_subplot(gs[0, :2])
    ax_s = fig.add_subplot(gs[0, 2])
    ax_b = fig.add_subplot(gs[0, 3])
    tz = getattr(m.index, "tz", None)
    finite_any = np.isfinite(m.to_numpy()).any() or np.isfinite(p.to_numpy()).any()
    if isinstance(m.index, pd.DatetimeIndex) and finite_any:
        idx, mv_t, pv_t = _with_gaps(m.index, m.to_numpy(), p.to_numpy())
        style = dict(marker="o", ms=3.5) if len(m) <= FEW_POINTS else {}
        ax_t.plot(idx.to_pydatetime(), mv_t, lw=0.8, label=measured_label, color="0.3", **style)
        ax_t.plot(idx.to_pydatetime(), pv_t, lw=0.9, label=predicted_label, color="tab:red", **style)
        loc = AutoDateLocator(tz=tz, maxticks=8)
        ax_t.xaxis.set_major_locator(loc)
        ax_t.xaxis.set_major_formatter(ConciseDateFormatter(loc, tz=tz))
        ax_t.set_ylabel(f"{quantity} [{unit}]")
        daily = bool((m.index == m.index.normalize()).all())
        ax_t.set_xlabel(("day" if daily else "local time") + (f" ({tz})" if tz is not None else ""))
        _legend_above(ax_t)
        ax_t.grid(alpha=0.3)
    elif finite_any:
        ax_t.plot(m.index, m.to_numpy(), lw=0.8, label=measured_label, color="0.3")
        ax_t.plot(m.index, p.to_numpy(), lw=0.9, label=predicted_label, color="tab:red")
        ax_t.set_ylabel(f"{quantity} [{unit}]")
        _legend_above(ax_t)
        ax_t.grid(alpha=0.3)
    else:
        _empty(ax_t, f"no {quantity} data: every sample is missing")
    mv, pv = m.to_numpy()[ok], p.to_numpy()[ok]
    if mv.size:
        lo, hi = float(min(mv.min(), pv.min())), float(max(mv.max(), pv.max()))
        ax_s.scatter(mv, pv, s=4 if mv.size > FEW_POINTS else 14, alpha=0.4 if mv.size > FEW_POINTS else 0.8,
                     color="tab:blue", label=f"{mv.size} pairs")
        ax_s.plot([lo, hi], [lo, hi], color="k", lw=0.8, label="y = x")
        _legend_above(ax_s, ncol=2)
        mean = 0.5 * (mv + pv)
        diff = pv - mv
        bias, sd = float(diff.mean()), float(diff.std(ddof=1)) if diff.size > 1 else 0.0
        ax_b.scatter(mean, diff, s=4 if mv.size > FEW_POINTS else 14, alpha=0.4 if mv.size > FEW_POINTS else 0.8,
                     color="tab:blue")
        for y, style, lab in ((bias, "-", f"mean {bias:+.2f}"), (bias + 1.96 * sd, "--", f"+1.96 SD {bias + 1.96 * sd:+.2f}"),
                              (bias - 1.96 * sd, "--", f"-1.96 SD {bias - 1.96 * sd:+.2f}")):
            ax_b.axhline(y, color="k", ls=style, lw=0.8, label=lab)
        _legend_above(ax_b, ncol=2)
        ax_s.set_xlabel(f"{measured_label} [{unit}]")
        ax_s.set_ylabel(f"{predicted_label} [{unit}]")
        ax_s.grid(alpha=0.3)
        ax_b.set_xlabel(f"mean of the two [{unit}]")
        ax_b.set_ylabel(f"{predicted_label} - {measured_label.split(' (')[0]} [{unit}]")
        ax_b.grid(alpha=0.3)
    else:
        _empty(ax_s, f"no pairs: {measured_label} and {predicted_label}\nare never both present")
        _empty(ax_b, "no Bland-Altman without pairs")
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

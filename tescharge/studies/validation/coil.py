r"""Validation of the coil submodel: the paper's Table 7 and the limit temperature against the emulator's truth.

Scores a fitted :class:`~tescharge.surrogates.coil.HybridCoilModel` (and, if given, its
wet-only variant and the smooth surrogate
:class:`~tescharge.surrogates.coil_limit.SmoothCoilLimit`) on the test days:

* :func:`validation_metrics` — per test week and pooled: the supply-air temperature and
  the capacity on the rated rows (the paper's Table 7 [1]_, ASHRAE Guideline 14 figures
  [2]_), the capacity against the true coil duty, and the limit temperature [K] against
  the emulator's ``true_t_lim_c``, by regime (dry/wet);
* :func:`metrics_table` and :func:`markdown_table` — the same as a Table 7-style frame and
  as Markdown lines (with :func:`~tescharge.surrogates.coil_limit.smooth_fidelity`);
* :func:`validation_figures` — the rated-row scatter and the limit in time (matplotlib).

The paper's figures and the targets are :data:`~tescharge.studies.validation.paper.PAPER_TABLE7`
and :data:`~tescharge.studies.validation.paper.COIL_TARGETS`.

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, §3.4, Table 7.
.. [2] ASHRAE Guideline 14-2014, Measurement of Energy, Demand, and Water Savings.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ... import psychrometrics as psy
from ...metrics import guideline14
from ...surrogates.coil import HybridCoilModel, estimated_duty_kw, rated_mask
from ...surrogates.coil_limit import SmoothCoilLimit
from ...surrogates.data import iso_weeks
from .paper import COIL_TARGETS, PAPER_TABLE7

__all__ = [
    "validation_metrics",
    "metrics_table",
    "markdown_table",
    "validation_figures",
]

_MIN_ROWS_PER_WEEK = 10


def _limit_stats(err, met, above):
    err = np.asarray(err, float)
    if err.size == 0:
        return {"rmse_k": float("nan"), "bias_k": float("nan"), "mae_k": float("nan"), "p95_abs_k": float("nan"),
                "n": 0, "n_not_met": 0, "n_above_range": 0}
    return {"rmse_k": float(np.sqrt(np.mean(err ** 2))), "bias_k": float(err.mean()),
            "mae_k": float(np.mean(np.abs(err))), "p95_abs_k": float(np.quantile(np.abs(err), 0.95)),
            "n": int(err.size), "n_not_met": int((~met).sum()), "n_above_range": int(above.sum())}


def validation_metrics(model: HybridCoilModel, test_frame: pd.DataFrame, *, wet_only: HybridCoilModel | None = None,
                       smooth: SmoothCoilLimit | None = None, t_range=(0.0, 25.0)) -> dict:
    r"""The coil figures of the validation study, per test week and on average.

    Parameters
    ----------
    model : HybridCoilModel
        Fitted (both regimes).
    test_frame : DataFrame
        Test days: BAS columns, and for judging the hidden truths ``true_q_coil_kw``,
        ``true_q_demand_kw``, ``true_t_lim_c`` (figures that need a missing truth are left out).
    wet_only : HybridCoilModel, optional
        The same model fitted with ``regimes="wet"``: its limit-temperature error shows
        what the dry regime is worth.
    smooth : SmoothCoilLimit, optional
        Its limit temperature is judged the same way (inputs outside its envelope are
        extrapolation; their share is reported).
    t_range : (float, float), default (0, 25)
        Inlet range of :meth:`~tescharge.surrogates.coil.HybridCoilModel.limit_temperature_c` [°C].

    Returns
    -------
    dict
        ``weeks``: ISO-week labels with at least 10 rated rows; ``table7``: for
        ``"supply_air"`` (measured ``t_sa_c`` against
        :meth:`~tescharge.surrogates.coil.HybridCoilModel.predict_supply_air_c`),
        ``"capacity"`` (the eq. 5 duty ``Q_est`` against the model's capacity at the
        measured inlet) and ``"capacity_true"`` (``true_q_coil_kw`` against it), each
        ``{week: guideline14, "ave": mean of the weekly figures, "all": pooled}``, on
        the rated rows of the test frame; ``t_lim``: for ``"both"`` (``model``), and
        ``"wet_only"`` / ``"smooth"`` if given, ``{week: stats, "all": stats,
        "by_regime": {"dry": ..., "wet": ...}}`` with stats ``rmse_k, bias_k, mae_k,
        p95_abs_k, n, n_not_met, n_above_range`` of the model's limit (load
        ``true_q_demand_kw``, air from the BAS ``t_ra_c``/``rh_ra_pct``) minus
        ``true_t_lim_c``, over fan-on rows whose truth is a limit inside ``t_range``
        (strictly; the emulator writes 0 °C for "none meets" and the mixed-air
        temperature for "no cooling needed"); ``dry``/``wet``: truth above/below the
        return-air dew point. ``paper``: :data:`~tescharge.studies.validation.paper.PAPER_TABLE7`;
        ``targets``: :data:`~tescharge.studies.validation.paper.COIL_TARGETS`.
        ``headline``: the flat figures of the study, pooled over all rated test rows (the
        paper's Table 7 is one pooled row; only one test week has 10 rated rows):
        ``coil_sa_t_cvrmse_pct``, ``coil_sa_t_r2``, ``coil_q_cvrmse_pct``, ``coil_q_r2``,
        ``coil_q_true_cvrmse_pct``, ``t_lim_rmse_vs_truth_k`` and, when given,
        ``t_lim_rmse_vs_truth_wet_only_k``, ``t_lim_rmse_vs_truth_smooth_k``.

    Notes
    -----
    ``true_q_demand_kw`` is a total duty of the emulator's mixed air; the model's
    capacity is in the metric of eq. 5 (return-air ΔT over SHR = 0.8), so the limit
    comparison also judges that assumption.
    """
    model._check_fitted()
    labels = np.empty(len(test_frame), dtype=object)
    pos = pd.Series(np.arange(len(test_frame)), index=test_frame.index)
    all_weeks = []
    for lab, part in iso_weeks(test_frame):
        labels[pos.loc[part.index].to_numpy()] = lab
        all_weeks.append(lab)
    rated = rated_mask(test_frame, model.rated_valve_pct)
    r = test_frame.loc[rated]
    lab_r = labels[rated]
    q_cap = model.predict(r)["q_cap_kw"].to_numpy(float)
    t_sa_hat = model.predict_supply_air_c(r)
    q_est = estimated_duty_kw(r["t_ra_c"], r["t_sa_c"], r["rh_ra_pct"], model.m_air_kgs, model.shr)
    pairs = {"supply_air": (r["t_sa_c"].to_numpy(float), t_sa_hat), "capacity": (np.asarray(q_est, float), q_cap)}
    if "true_q_coil_kw" in r.columns:
        pairs["capacity_true"] = (r["true_q_coil_kw"].to_numpy(float), q_cap)
    weeks = [w for w in all_weeks if (lab_r == w).sum() >= _MIN_ROWS_PER_WEEK]
    table = {}
    for name, (y, f) in pairs.items():
        res = {w: guideline14(y[lab_r == w], f[lab_r == w]) for w in weeks}
        if weeks:
            res["ave"] = {k: float(np.mean([res[w][k] for w in weeks])) for k in ("nmbe_pct", "cvrmse_pct", "r2", "rmse")}
            res["ave"]["n"] = int(sum(res[w]["n"] for w in weeks))
        res["all"] = guideline14(y, f)
        table[name] = res
    out = {"weeks": weeks, "table7": table, "n_rated": int(rated.sum()), "paper": PAPER_TABLE7,
           "targets": COIL_TARGETS}
    if {"true_q_demand_kw", "true_t_lim_c"} <= set(test_frame.columns):
        t_lo, t_hi = (float(v) for v in t_range)
        on = test_frame["fan_on"].to_numpy(float) > 0.5
        truth = test_frame["true_t_lim_c"].to_numpy(float)
        with np.errstate(invalid="ignore"):
            sel = on & np.isfinite(truth) & (truth > t_lo) & (truth < t_hi)
        if "t_ma_c" in test_frame.columns:
            sel &= truth < test_frame["t_ma_c"].to_numpy(float) - 1e-3
        f = test_frame.loc[sel]
        q_req = f["true_q_demand_kw"].to_numpy(float)
        t_ra, rh = f["t_ra_c"].to_numpy(float), f["rh_ra_pct"].to_numpy(float)
        tr = truth[sel]
        lab_l = labels[sel]
        dry = tr >= psy.dew_point_c(t_ra, rh)
        runs = {"both": model}
        if wet_only is not None:
            runs["wet_only"] = wet_only
        results = {}
        for name, m in runs.items():
            lim = m.limit_temperature_c(q_req, t_ra, rh, t_range=t_range)
            results[name] = (lim.t_lim_c, lim.met, lim.above_range)
        if smooth is not None:
            ts = smooth.limit_c(q_req, t_ra, rh)
            results["smooth"] = (ts, np.ones(ts.shape, bool), np.zeros(ts.shape, bool))
        lim_out = {}
        for name, (t_hat, met, above) in results.items():
            e = t_hat - tr
            d = {w: _limit_stats(e[lab_l == w], met[lab_l == w], above[lab_l == w]) for w in all_weeks
                 if (lab_l == w).sum() > 0}
            d["all"] = _limit_stats(e, met, above)
            d["by_regime"] = {"dry": _limit_stats(e[dry], met[dry], above[dry]),
                              "wet": _limit_stats(e[~dry], met[~dry], above[~dry])}
            lim_out[name] = d
        if smooth is not None:
            inside = smooth.in_envelope(q_req, t_ra, rh)
            t_hat, met, above = results["smooth"]
            lim_out["smooth"]["share_in_envelope"] = float(np.mean(inside))
            lim_out["smooth"]["in_envelope"] = _limit_stats((t_hat - tr)[inside], met[inside], above[inside])
        out["t_lim"] = lim_out
        out["t_lim_weeks"] = [w for w in all_weeks if (lab_l == w).sum() > 0]
    head = {"coil_sa_t_cvrmse_pct": table["supply_air"]["all"]["cvrmse_pct"],
            "coil_sa_t_r2": table["supply_air"]["all"]["r2"],
            "coil_q_cvrmse_pct": table["capacity"]["all"]["cvrmse_pct"],
            "coil_q_r2": table["capacity"]["all"]["r2"]}
    if "capacity_true" in table:
        head["coil_q_true_cvrmse_pct"] = table["capacity_true"]["all"]["cvrmse_pct"]
    if "t_lim" in out:
        head["t_lim_rmse_vs_truth_k"] = out["t_lim"]["both"]["all"]["rmse_k"]
        if "wet_only" in out["t_lim"]:
            head["t_lim_rmse_vs_truth_wet_only_k"] = out["t_lim"]["wet_only"]["all"]["rmse_k"]
        if "smooth" in out["t_lim"]:
            head["t_lim_rmse_vs_truth_smooth_k"] = out["t_lim"]["smooth"]["all"]["rmse_k"]
    out["headline"] = head
    return out


def metrics_table(metrics: dict) -> pd.DataFrame:
    """:func:`validation_metrics` as a Table 7-style frame: one row per week (plus ave, all, paper)."""
    rows = []
    t7 = metrics["table7"]
    lim = metrics.get("t_lim", {})
    for lab in metrics["weeks"] + ["ave", "all"]:
        row = {"week": lab}
        for name, short in (("supply_air", "sa"), ("capacity", "q"), ("capacity_true", "q_true")):
            if name in t7 and lab in t7[name]:
                r = t7[name][lab]
                row.update({f"{short}_nmbe_pct": r["nmbe_pct"], f"{short}_cvrmse_pct": r["cvrmse_pct"],
                            f"{short}_r2": r["r2"]})
        row["n_rated"] = t7["supply_air"][lab]["n"] if lab in t7["supply_air"] else np.nan
        for name in ("both", "wet_only", "smooth"):
            if name in lim and lab in lim[name]:
                row[f"t_lim_rmse_k_{name}"] = lim[name][lab]["rmse_k"]
        rows.append(row)
    p = metrics["paper"]
    rows.append({"week": "paper", "sa_nmbe_pct": p["supply_air"]["nmbe_pct"], "sa_cvrmse_pct": p["supply_air"]["cvrmse_pct"],
                 "sa_r2": p["supply_air"]["r2"], "q_nmbe_pct": p["capacity"]["nmbe_pct"],
                 "q_cvrmse_pct": p["capacity"]["cvrmse_pct"], "q_r2": p["capacity"]["r2"]})
    return pd.DataFrame(rows).set_index("week")


def markdown_table(metrics: dict, fidelity: dict | None = None) -> list[str]:
    """Lines of a Markdown report of :func:`validation_metrics` (and
    :func:`~tescharge.surrogates.coil_limit.smooth_fidelity`)."""
    t7 = metrics["table7"]
    lines = ["| rows | supply air NMBE [%] | CV(RMSE) [%] | R² | capacity NMBE [%] | CV(RMSE) [%] | R² | "
             "capacity vs true CV(RMSE) [%] | n |", "|---|---|---|---|---|---|---|---|---|"]
    for lab in metrics["weeks"] + ["ave", "all"]:
        if lab not in t7["supply_air"]:
            continue
        a, q = t7["supply_air"][lab], t7["capacity"][lab]
        qt = t7.get("capacity_true", {}).get(lab, {}).get("cvrmse_pct", float("nan"))
        lines.append(f"| {lab} | {a['nmbe_pct']:.2f} | {a['cvrmse_pct']:.2f} | {a['r2']:.2f} | {q['nmbe_pct']:.2f} | "
                     f"{q['cvrmse_pct']:.2f} | {q['r2']:.2f} | {qt:.2f} | {a['n']} |")
    p = metrics["paper"]
    lines.append(f"| paper | {p['supply_air']['nmbe_pct']:.2f} | {p['supply_air']['cvrmse_pct']:.2f} | "
                 f"{p['supply_air']['r2']:.2f} | {p['capacity']['nmbe_pct']:.2f} | {p['capacity']['cvrmse_pct']:.2f} | "
                 f"{p['capacity']['r2']:.2f} | | |")
    lim = metrics.get("t_lim")
    if lim:
        lines += ["", "Limit temperature against the emulator's truth (load `true_q_demand_kw`, BAS return air):", "",
                  "| model | RMSE [K] | bias [K] | RMSE dry [K] | RMSE wet [K] | n | not met | above range |",
                  "|---|---|---|---|---|---|---|---|"]
        for name, d in lim.items():
            a = d["all"]
            lines.append(f"| {name} | {a['rmse_k']:.2f} | {a['bias_k']:+.2f} | {d['by_regime']['dry']['rmse_k']:.2f} | "
                         f"{d['by_regime']['wet']['rmse_k']:.2f} | {a['n']} | {a['n_not_met']} | {a['n_above_range']} |")
        lines.append(f"\nTarget RMSE <= {COIL_TARGETS['t_lim_rmse_k']} K.")
    if fidelity:
        a, b = fidelity["vs_smooth_hybrid"], fidelity["vs_tree_hybrid"]
        lines += ["", f"Smooth surrogate on {fidelity['n']} held-out points of its envelope: against the smooth "
                  f"hybrid max {a['max_abs_k']:.3f} K, RMS {a['rms_k']:.3f} K (target max <= "
                  f"{COIL_TARGETS['smooth_max_abs_k']} K); against the tree hybrid max {b['max_abs_k']:.3f} K, "
                  f"RMS {b['rms_k']:.3f} K."]
    return lines


def validation_figures(model: HybridCoilModel, test_frame: pd.DataFrame, folder, *,
                       smooth: SmoothCoilLimit | None = None, t_range=(0.0, 25.0)) -> list:
    """Figures of the coil validation; returns their paths.

    * ``coil_rated.png``: supply-air temperature and capacity on the rated test rows,
      model against the BAS (and the true duty where present);
    * ``coil_t_lim.png`` (needs ``true_q_demand_kw``, ``true_t_lim_c``): the limit in time
      over the fan-on test steps against the truth and the actual inlet, and its error
      against the truth's margin above the return-air dew point.
    """
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    rated = rated_mask(test_frame, model.rated_valve_pct)
    r = test_frame.loc[rated]
    q_cap = model.predict(r)["q_cap_kw"].to_numpy(float)
    q_est = estimated_duty_kw(r["t_ra_c"], r["t_sa_c"], r["rh_ra_pct"], model.m_air_kgs, model.shr)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    t_sa = r["t_sa_c"].to_numpy(float)
    ax[0].scatter(t_sa, model.predict_supply_air_c(r), s=8)
    lim = [np.nanmin(t_sa) - 0.5, np.nanmax(t_sa) + 0.5]
    ax[0].plot(lim, lim, color="0.5", lw=0.8)
    ax[0].set(xlabel="measured supply air [°C]", ylabel="model [°C]", title="Supply air, rated test rows")
    ax[1].scatter(q_est, q_cap, s=8, label="BAS eq. 5 duty")
    if "true_q_coil_kw" in r.columns:
        ax[1].scatter(r["true_q_coil_kw"], q_cap, s=8, marker="x", label="true duty (judging)")
    qq = [0.0, float(np.nanmax(np.r_[q_cap, q_est])) * 1.05]
    ax[1].plot(qq, qq, color="0.5", lw=0.8)
    ax[1].set(xlabel="measured capacity [kW]", ylabel="model capacity [kW]", title="Capacity, rated test rows")
    ax[1].legend()
    p = folder / "coil_rated.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    if {"true_q_demand_kw", "true_t_lim_c"} <= set(test_frame.columns):
        on = test_frame["fan_on"].to_numpy(float) > 0.5
        f = test_frame.loc[on]
        lim_m = model.limit_temperature_c(f["true_q_demand_kw"].to_numpy(float), f["t_ra_c"].to_numpy(float),
                                          f["rh_ra_pct"].to_numpy(float), t_range=t_range).t_lim_c
        truth = f["true_t_lim_c"].to_numpy(float)
        x = np.arange(len(f))
        fig, ax = plt.subplots(1, 2, figsize=(14, 4.2), constrained_layout=True,
                               gridspec_kw={"width_ratios": [3, 1]})
        ax[0].plot(x, truth, lw=0.7, color="0.3", label="truth (emulator)")
        ax[0].plot(x, lim_m, lw=0.7, color="tab:red", label="hybrid")
        if smooth is not None:
            ax[0].plot(x, smooth.limit_c(f["true_q_demand_kw"], f["t_ra_c"], f["rh_ra_pct"]), lw=0.6,
                       color="tab:blue", label="smooth surrogate")
        ax[0].plot(x, f["t_chws_c"].to_numpy(float), lw=0.6, color="tab:green", label="actual inlet (BAS)")
        ax[0].set(xlabel="fan-on step of the test weeks", ylabel="limit temperature [°C]",
                  title="Coil limit temperature")
        ax[0].legend(ncol=4, fontsize=8)
        margin = truth - psy.dew_point_c(f["t_ra_c"].to_numpy(float), f["rh_ra_pct"].to_numpy(float))
        ax[1].scatter(margin, lim_m - truth, s=3)
        ax[1].axhline(0.0, color="0.5", lw=0.8)
        ax[1].set(xlabel="truth - return-air dew point [K]", ylabel="hybrid - truth [K]", title="Error by regime")
        p = folder / "coil_t_lim.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths

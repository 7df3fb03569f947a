"""What the building automation system records: noisy 1-min samples -> 5-min trend points.

The paper's preprocessing (§4.1): temperatures and other analogue points are
sampled every minute; each 5-min point is the mean of its five samples after
excluding the top and bottom 10 %. Ten percent of five samples is half a
sample, so the rule cannot be applied literally; we round up and drop the
largest and the smallest sample (the mean of the middle three). A binary
signal (fan status) is on when at least three of the five minutes are on.
Points are labelled with the start of their interval.

Hidden truths (``true_`` columns) are plain 5-min means of the 1-min values,
without noise.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from .config import BuildingConfig


def trimmed_block_mean(values: np.ndarray, block: int) -> np.ndarray:
    """Mean of each block of ``block`` consecutive rows without its largest and smallest
    value (plain mean for blocks of fewer than three). Works along axis 0."""
    values = np.asarray(values, float)
    n = values.shape[0]
    full = n // block
    head = values[: full * block].reshape((full, block) + values.shape[1:])
    s = np.sort(head, axis=1)
    out = s[:, 1:-1].mean(axis=1) if block >= 3 else s.mean(axis=1)
    rest = values[full * block:]
    if len(rest):
        if len(rest) >= 3:
            r = np.sort(rest, axis=0)[1:-1].mean(axis=0)
        else:
            r = rest.mean(axis=0)
        out = np.concatenate([out, r[None, ...]], axis=0)
    return out


def block_mean(values: np.ndarray, block: int) -> np.ndarray:
    """Plain mean of blocks of ``block`` rows, ignoring NaN (all-NaN blocks give NaN)."""
    values = np.asarray(values, float)
    n = values.shape[0]
    pad = (-n) % block
    if pad:
        values = np.concatenate([values, np.full((pad,) + values.shape[1:], np.nan)])
    v = values.reshape((-1, block) + values.shape[1:])
    with np.errstate(invalid="ignore"):
        cnt = np.isfinite(v).sum(axis=1)
        tot = np.nansum(v, axis=1)
        return np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan)


def majority_vote(flags: np.ndarray, block: int) -> np.ndarray:
    """1 where more than half of a block's samples are on (3 of 5), else 0 [int8]."""
    f = np.asarray(flags, float)
    f = np.concatenate([f, np.zeros((-len(f)) % block)])
    return (f.reshape(-1, block).sum(axis=1) >= block // 2 + 1).astype(np.int8)


def bas_frame(trace: pd.DataFrame, weather: pd.DataFrame, truths: pd.DataFrame,
              cfg: BuildingConfig, rng: np.random.Generator, ref: int) -> pd.DataFrame:
    """The 5-min frame of BAS points, weather and hidden truths (see ``DESIGN.md`` §2)."""
    block = int(round(cfg.bas.output_step_min * 60 / cfg.step_s))
    f = cfg.floors[ref]
    r = f.name
    bas = cfg.bas
    fan = trace["fan_on"].to_numpy().astype(float)
    t_ra = trace[f"t_ra_c__{r}"].to_numpy()
    w_room = trace[f"w_room__{r}"].to_numpy()
    p = weather["p_oa_pa"].to_numpy()
    rh_ra = np.clip(psy.relative_humidity_pct(t_ra, w_room, p), 0.0, 100.0)
    t_ea = t_ra + fan * f.exhaust_fan_rise_k
    m_w = trace[f"m_w_kgs__{r}"].to_numpy()
    t_chws = trace["t_chws_c"].to_numpy()
    t_chwr = np.where(m_w > 1e-6, trace[f"t_wo_c__{r}"].to_numpy(), t_chws)
    valve = 100.0 * trace[f"valve__{r}"].to_numpy()
    n_s = cfg.tank.n_sensors
    layers = trace[[f"t_tes_l{i + 1:02d}_c" for i in range(n_s)]].to_numpy()
    top_i = min(2, n_s - 1)           # TE3
    bot_i = max(n_s - 2, 0)           # TE15 of 16
    m_tes = trace["m_sec_kgs"].to_numpy() - trace["m_hp_kgs"].to_numpy()

    def noisy(v, sigma):
        return v + rng.normal(0.0, sigma, size=np.shape(v))

    sig_t = bas.noise_t_k
    analog = {
        "t_ea_c": noisy(t_ea, sig_t),
        "t_ra_c": noisy(t_ra, sig_t),
        "t_oa_c": noisy(weather["t_oa_c"].to_numpy(), sig_t),
        "t_ma_c": noisy(trace[f"t_ma_c__{r}"].to_numpy(), sig_t),
        "t_sa_c": noisy(trace[f"t_sa_c__{r}"].to_numpy(), sig_t),
        "t_set_c": trace["t_set_c"].to_numpy(),
        "rh_ra_pct": np.clip(noisy(rh_ra, bas.noise_rh_pct), 0.0, 100.0),
        "valve_pct": np.clip(noisy(valve, bas.noise_valve_pct) * (valve > 0), 0.0, 100.0),
        "t_chws_c": noisy(t_chws, sig_t),
        "t_chwr_c": noisy(t_chwr, sig_t),
        "t_tes_top_c": noisy(layers[:, top_i], sig_t),
        "t_tes_bot_c": noisy(layers[:, bot_i], sig_t),
    }
    for i in range(n_s):
        analog[f"t_tes_l{i + 1:02d}_c"] = noisy(layers[:, i], sig_t)
    analog["m_tes_kgs"] = noisy(m_tes, 0.05) * (np.abs(m_tes) > 1e-6)
    analog["t_tes_sup_c"] = noisy(trace["t_tes_out_c"].to_numpy(), sig_t)
    analog["t_tes_ret_c"] = noisy(trace["t_tes_ret_c"].to_numpy(), sig_t)
    index = trace.index[::block]
    cols = {name: trimmed_block_mean(v, block) for name, v in analog.items()}
    cols["fan_on"] = majority_vote(fan, block)
    # the BAS schedule's occupied mode (the AHUs may run before it: optimal start)
    cols["occupied_on"] = majority_vote(trace["occupied"].to_numpy(), block)
    cols["hp_on"] = majority_vote(trace["q_hp_kw"].to_numpy() > 0, block)
    cols["q_hp_kw"] = block_mean(trace["q_hp_kw"].to_numpy(), block)
    cols["p_hp_kw"] = block_mean(trace["p_hp_kw"].to_numpy(), block)
    cols["t_hp_sup_c"] = block_mean(trace["t_hp_sup_c"].to_numpy(), block)
    for c in ("rh_oa_pct", "p_oa_pa", "ghi_wm2", "poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2"):
        cols[c] = block_mean(weather[c].to_numpy(), block)
    # Hidden truths.
    names = [fl.name for fl in cfg.floors]
    q_coil = np.stack([trace[f"q_coil_kw__{nm}"].to_numpy() for nm in names], axis=1)
    demand = truths[[f"true_q_demand_{nm}_kw" for nm in names]].to_numpy()
    cols["true_q_coil_kw"] = block_mean(q_coil[:, ref], block)
    cols["true_m_w_kgs"] = block_mean(m_w, block)
    cols["true_q_demand_kw"] = block_mean(demand[:, ref], block)
    for j, nm in enumerate(names):
        cols[f"true_q_demand_{nm}_kw"] = block_mean(demand[:, j], block)
    cols["true_q_building_kw"] = block_mean(demand.sum(axis=1), block)
    cols["true_q_coil_building_kw"] = block_mean(q_coil.sum(axis=1), block)
    cols["true_t_lim_c"] = block_mean(truths[f"true_t_lim_{r}_c"].to_numpy(), block)
    cols["true_t_tes_avg_c"] = block_mean(trace["t_tes_avg_c"].to_numpy(), block)
    cols["true_t_tes_out_c"] = block_mean(trace["t_tes_out_c"].to_numpy(), block)
    cols["true_q_tes_kw"] = block_mean(trace["q_tes_kw"].to_numpy(), block)
    cols["true_t_room_c"] = block_mean(trace[f"t_room_c__{r}"].to_numpy(), block)
    cols["true_w_room"] = block_mean(w_room, block)
    cols["true_working_day"] = trace["working_day"].to_numpy()[::block]
    frame = pd.DataFrame(cols, index=index)
    frame.index.name = "time"
    return frame

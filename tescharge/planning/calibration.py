"""The submodels calibrated on the emulated summer, with their robust back-offs, cached.

:func:`calibrated_submodels` is what a plan needs before it can solve a day: the
day-ahead problem's :class:`~tescharge.formulation.profiles.Submodels` fitted on the BAS view
of the emulated July-September with its commissioning test of warm charges
(:func:`~tescharge.planning.datasets.emulated_season` with ``commissioning=True``,
:mod:`tescharge.planning.commissioning`), each on its calibration split
(:data:`tescharge.surrogates.data.SPLITS`): indoor humidity, zone load, the coil limit's
chain (:func:`~tescharge.surrogates.coil_inputs.fit_coil_limit`), the TES outlet, the tank's
load and the plate exchanger. The robust mode's :class:`~tescharge.formulation.settings.Backoffs`
are the conformal margin of a closed-loop run of the season's last weeks
(:func:`~tescharge.planning.margins.conformal_backoffs`); the submodel-by-submodel quantiles of
:func:`measure_backoffs` are kept in ``meta.json`` for comparison. One calibration takes tens of
seconds (the season's emulation, when not cached, as long again); the result is written to the
cache folder (:func:`~tescharge.planning.datasets.cache_dir`) and kept in memory, so later calls
load it from disk in well under a second, or return the same object in the same process (and with it any
CasADi problem already built for it).

Cache layout: ``<cache_dir>/surrogates_<key>/`` with the model files of :data:`MODEL_FILES`
(:meth:`Surrogate.save`), ``building.json``, ``backoffs.json`` (:meth:`Backoffs.as_dict`) and
``meta.json`` (fit times, the key's inputs, the package version, the back-offs' evidence). ``key``
digests the emulated data set's inputs (:func:`~tescharge.planning.datasets.emulation_key`,
which covers the emulator's and the weather reader's sources), the sources of the surrogates,
the formulation, the planning modules the margins go through and this module, the plan defaults,
the quantile and the coil form. A folder is written under a temporary name and renamed into
place, so two processes racing never leave a half-written folder under the final name; a folder
that is incomplete or unreadable anyway (e.g. a file deleted by hand) is rebuilt.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError
from ..formulation.profiles import PROFILE_FIELDS, Submodels, day_profiles, derive, in_envelope, profile_expressions
from ..formulation.settings import Backoffs, Settings
from ..reporting import json_ready
from ..surrogates import humidity as hum_mod
from ..surrogates import tank_load as tank_mod
from ..surrogates import tes as tes_mod
from ..surrogates import zone_load as zone_mod
from ..surrogates.charging import ChargingModel
from ..surrogates.coil_inputs import fit_coil_limit
from ..surrogates.data import (
    SHR,
    bas_view,
    frame_period,
    margin_period_for,
    operating_days,
    operating_mask,
    select_days,
    split,
    splits_for,
)
from ..surrogates.optimal_start import OptimalStartModel
from ..surrogates.plate_hx import PlateHXModel
from .datasets import cache_dir, emulated_season, emulation_key, files_digest, summer_period
from .margins import conformal_backoffs

log = logging.getLogger("tescharge.planning")

_PKG = Path(__file__).resolve().parents[1]

COIL_FORMS = ("sx", "bspline", "cells")
"""Forms of the coil limit's CasADi function (:attr:`Submodels.coil_form`)."""

MODEL_NAMES = ("humidity", "zone_load", "smooth_coil", "tes", "coil", "tank_load", "plate_hx", "coil_inputs",
               "charging", "optimal_start")
"""The fitted submodels of a calibration (:func:`fit_submodels`), each saved as ``<name>.json``."""
MODEL_FILES = tuple(f"{name}.json" for name in MODEL_NAMES)
"""The fitted submodels' files in a cache folder (the names :meth:`Submodels.load` reads)."""
CACHE_FILES = MODEL_FILES + ("building.json", "backoffs.json", "meta.json")
"""Every file of a complete cache folder."""

BACKOFF_SPLITS = {"load_factor": "tes", "limit_k": "coil", "outlet_k": "tes"}
"""The submodel whose test split (:data:`tescharge.surrogates.data.SPLITS`) each back-off is measured on."""

_MEMO: dict[str, Submodels] = {}


# ---------------------------------------------------------------------------------------------
# fitting
# ---------------------------------------------------------------------------------------------
def fit_submodels(frame: pd.DataFrame, splits: dict | None = None, *, tes=None) -> tuple[dict, dict]:
    """Fit the four submodels on their calibration splits of the BAS view of ``frame``.

    Parameters
    ----------
    frame : DataFrame
        An emulated season (:func:`~tescharge.planning.datasets.emulated_season`) or a building's
        checked BAS data (:func:`~tescharge.planning.bas_import.check_bas`); hidden ``true_`` columns
        are dropped first (:func:`~tescharge.surrogates.data.bas_view`).
    splits : dict, optional
        The calendar splits (:func:`~tescharge.surrogates.data.splits_for`); default the shares of
        :data:`~tescharge.surrogates.data.SPLIT_FRACTIONS` of the frame's days.
    tes : TESModel, optional
        The unfitted TES model (e.g. with the building's tank volume); default ``TESModel()``.

    Returns
    -------
    (dict, dict)
        ``models``: ``humidity`` (:class:`IndoorHumidityModel`), ``zone_load``
        (:class:`ZoneLoadModel`), ``tes`` (:class:`TESModel`), each fitted on
        ``split(bas, name)[0]``; ``coil_inputs``, ``coil`` and ``smooth_coil`` (the coil limit's
        chain on the mixed air, :func:`~tescharge.surrogates.coil_inputs.fit_coil_limit`, on the
        coil split); ``tank_load`` (:class:`~tescharge.surrogates.tank_load.TankLoadModel`, on the
        TES split, with the zone-load model's forecasts), ``plate_hx``
        (:class:`~tescharge.surrogates.plate_hx.PlateHXModel`), ``charging`` and ``optimal_start``
        (:class:`~tescharge.surrogates.optimal_start.OptimalStartModel`, on the TES split);
        ``seconds``: the fit time of each [s].
    """
    bas = bas_view(frame)
    splits = splits or splits_for(*frame_period(bas))
    models, seconds = {}, {}
    from ..progress import stage

    stage("fitting the submodels: humidity, zone load, TES outlet, coil limit, tank load, plate exchanger")
    for name, make in (("humidity", hum_mod.IndoorHumidityModel), ("zone_load", zone_mod.ZoneLoadModel),
                       ("tes", lambda: tes if tes is not None else tes_mod.TESModel())):
        t = time.perf_counter()
        models[name] = make().fit(split(bas, name, splits)[0])
        seconds[name] = time.perf_counter() - t
        log.info("fitted %s in %.1f s", name, seconds[name])
    t = time.perf_counter()
    models["coil_inputs"], models["coil"], models["smooth_coil"] = fit_coil_limit(split(bas, "coil", splits)[0])
    seconds["coil"] = time.perf_counter() - t
    t = time.perf_counter()
    models["tank_load"] = tank_mod.TankLoadModel().fit(split(bas, "tes", splits)[0], zone_load=models["zone_load"])
    seconds["tank_load"] = time.perf_counter() - t
    log.info("fitted tank_load in %.1f s: %s", seconds["tank_load"], models["tank_load"].fit_info_)
    models["plate_hx"] = PlateHXModel().fit(split(bas, "tes", splits)[0])
    models["charging"] = ChargingModel().fit(split(bas, "tes", splits)[0])
    models["optimal_start"] = OptimalStartModel().fit(split(bas, "tes", splits)[0])
    log.info("fitted optimal_start: %s", models["optimal_start"].fit_info_)
    return models, seconds


# ---------------------------------------------------------------------------------------------
# back-offs
# ---------------------------------------------------------------------------------------------
def _measured_load_kw(frame: pd.DataFrame) -> np.ndarray:
    return zone_mod.measured_sensible_load_kw(frame["t_ra_c"], frame["t_sa_c"], frame["rh_ra_pct"],
                                              frame["p_oa_pa"], frame["fan_on"])


def fit_building_scale(models: Submodels, frame: pd.DataFrame, split_name: str = "tes",
                       splits: dict | None = None) -> tuple[float, dict]:
    """The tank's discharge over the reference floor's planned coil duty, from what the BAS records.

    Over the operating steps of the training days of ``split_name``: the tank energy the BAS
    measures (``m_tes_kgs * c_p * (t_tes_ret_c - t_tes_sup_c)`` while the tank discharges) over the
    reference floor's coil duty the plan would use (the zone-load model's ``q_req_kw`` on the
    measured inputs, divided by the paper's SHR). The plan's tank load is this ratio times the
    reference coil duty; the paper takes it as the ratio of coil ratings (five floors).

    Returns
    -------
    (float, dict)
        The ratio [-] and its evidence: days, both energies [kWh], the daily ratios' mean and spread.
    """
    bas = bas_view(frame)
    splits = splits or splits_for(*frame_period(bas))
    train = split(bas, split_name, splits)[0]
    step_h = float(models.zone_load.step_s) / 3600.0
    cp = float(models.tes.cp_kj_kgk)
    e_tank, e_coil, ratios = 0.0, 0.0, []
    for d in operating_days(train):
        day = select_days(train, str(d), str(d))
        on = operating_mask(day)
        m = day["m_tes_kgs"].to_numpy(float)
        q_tank = np.where(m > 0, m * cp * (day["t_tes_ret_c"].to_numpy(float) - day["t_tes_sup_c"].to_numpy(float)),
                          0.0)
        q_coil = models.zone_load.predict(day)["q_req_kw"].to_numpy(float) / SHR
        et, ec = float(q_tank[on].sum() * step_h), float(q_coil[on].sum() * step_h)
        if ec > 0:
            e_tank, e_coil = e_tank + et, e_coil + ec
            ratios.append(et / ec)
    if not ratios or e_coil <= 0:
        raise InputError(f"fit_building_scale: no operating day with a positive planned coil duty in the "
                         f"{split_name} training split")
    scale = e_tank / e_coil
    return scale, {"building_scale": scale, "n_days": len(ratios), "tank_kwh": e_tank, "ref_coil_kwh": e_coil,
                   "daily_ratio_mean": float(np.mean(ratios)), "daily_ratio_std": float(np.std(ratios)),
                   "split": list(splits[split_name]["train"])}


def _limit_at_measured(models: Submodels, steps: pd.DataFrame, settings: Settings) -> tuple[np.ndarray, np.ndarray]:
    """The smoothed coil limit [°C] at the measured operating steps (sensible load from the BAS,
    return-air temperature and RH), through the same expressions as the plan's, and whether each
    step lies inside the limit's envelope."""
    n = len(steps)
    p = steps["p_oa_pa"].to_numpy(float)
    t_ra = steps["t_ra_c"].to_numpy(float)
    base = dict.fromkeys(PROFILE_FIELDS, np.zeros(n))
    t_oa = steps["t_oa_c"].to_numpy(float)
    w_oa = psy.humidity_ratio(t_oa, steps["rh_oa_pct"].to_numpy(float), p)
    latent = np.zeros(n)
    if models.tank_load is not None:
        latent = models.tank_load.latent_kw(w_oa, p)
    base.update(q_req_kw=_measured_load_kw(steps), t_room_c=t_ra, p_pa=p,
                w_room=psy.humidity_ratio(t_ra, steps["rh_ra_pct"].to_numpy(float), p),
                t_set_c=steps["t_set_c"].to_numpy(float), t_oa_c=t_oa, w_oa=w_oa, oa_latent_kw=latent)
    e = profile_expressions(models, base, settings.vector(), (1.0, 0.0, 0.0))
    return np.asarray(e["t_lim_c"], float), in_envelope(models, e["q_coil_eq_kw"], e["t_coil_in_c"],
                                                        e["rh_coil_in_pct"])


def measure_backoffs(models: Submodels, frame: pd.DataFrame, quantile: float = 0.9,
                     splits: dict | None = None) -> tuple[Backoffs, dict]:
    r"""The robust mode's margins from the submodels' test splits, BAS columns only.

    Each margin is a quantile of a forecast error on the test split named in
    :data:`BACKOFF_SPLITS` (days after the calibration splits of every submodel involved:
    the zone-load model is trained on 1-14 July, the others up to 11 August), floored so
    that it never helps. Day forecasts are made as the plan makes them,
    :func:`~tescharge.formulation.profiles.day_profiles` on one calendar day (the RC model from
    midnight, started at that midnight's measured return air; the humidity model's recursive
    forecast driven by the RC room temperature), with the day's weather and schedule as
    measured, i.e. a perfect weather forecast.

    * ``load_factor`` [-] — TES test split, one value per operating day:
      :math:`\max(1, q_\alpha(E_{meas}/E_{pred}))` with :math:`E` the tank's energy over the day's
      operating steps, measured from the BAS
      (:func:`~tescharge.surrogates.tank_load.measured_tank_kw`) and planned (the day forecast's
      ``q_tes_kw``: the tank-load model, or the building scale).
    * ``limit_k`` [K] — coil test split, one value per operating step:
      :math:`\max(0, q_\alpha(T_{lim,s}(\hat Q/SHR, \hat T_{room}, \widehat{RH}) -
      T_{lim,s}(Q_{meas}/SHR, T_{RA}, RH_{RA})))`, how much the planned limit (at the forecast
      duty, room temperature and RH) overestimates the limit at what happened (measured
      sensible load, return-air temperature and RH), both through the same smoothed
      limit, coil form and expressions the NLP uses
      (:func:`~tescharge.formulation.profiles.profile_expressions` at default
      :class:`~tescharge.formulation.settings.Settings`, no back-offs).
    * ``outlet_k`` [K] — TES test split, one value per operating step with flow through the
      tank: :math:`\max(0, q_\alpha(T_{out,meas} - g(T_{0,meas}, T_{avg,meas})))`, the BAS outlet
      ``t_tes_sup_c`` minus the problem's outlet (:meth:`TESModel.operating_outlet_c`) at the
      day's measured start and the measured layer mean, without a start floor.

    Parameters
    ----------
    models : Submodels
        Fitted (its ``coil_form`` is the one the limit is evaluated with).
    frame : DataFrame
        The emulated season the models were calibrated on; ``true_`` columns are dropped.
    quantile : float
        The quantile :math:`\alpha` [-], in [0.5, 1).

    Returns
    -------
    (Backoffs, dict)
        The margins, and diagnostics: per margin the raw quantile (before the floor), the
        number of days / steps, the split's dates, and for ``limit_k`` the share of steps
        whose forecast or measured coil inputs lie outside the smooth limit's envelope.
    """
    if not 0.5 <= quantile < 1.0:
        raise InputError(f"measure_backoffs: quantile must lie in [0.5, 1), got {quantile}")
    bas = bas_view(frame)
    splits = splits or splits_for(*frame_period(bas))
    step_h = float(models.zone_load.step_s) / 3600.0
    info = {}

    # load factor: the tank's daily energy, measured over planned
    test = split(bas, BACKOFF_SPLITS["load_factor"], splits)[1]
    ratios = []
    for d in operating_days(test):
        day = select_days(test, str(d), str(d))
        on = operating_mask(day)
        e_pred = float(day_profiles(models, day).q_tes_kw.sum() * step_h)
        e_meas = float(tank_mod.measured_tank_kw(day)[on].sum() * step_h)
        if e_pred > 0:
            ratios.append(e_meas / e_pred)
    if not ratios:
        raise InputError("measure_backoffs: no operating day with a positive planned tank energy in the "
                         "tank-load test split")
    q_load = float(np.quantile(ratios, quantile))
    info["load_factor"] = {"raw": q_load, "n_days": len(ratios), "mean_ratio": float(np.mean(ratios)),
                           "split": list(splits[BACKOFF_SPLITS["load_factor"]]["test"])}

    # coil limit: planned inputs against the measured ones, step by step
    test = split(bas, BACKOFF_SPLITS["limit_k"], splits)[1]
    settings = Settings()
    diffs, outside, n_days = [], 0, 0
    for d in operating_days(test):
        day = select_days(test, str(d), str(d))
        on = operating_mask(day)
        plan = derive(day_profiles(models, day), settings)
        lim_meas, inside_meas = _limit_at_measured(models, day.loc[on], settings)
        diffs.append(plan.t_lim_c - lim_meas)
        outside += int((~(plan.coil_in_envelope & inside_meas)).sum())
        n_days += 1
    if not diffs:
        raise InputError("measure_backoffs: no operating day in the coil test split")
    diffs = np.concatenate(diffs)
    q_lim = float(np.quantile(diffs, quantile))
    info["limit_k"] = {"raw": q_lim, "n_days": n_days, "n_steps": int(diffs.size),
                       "mean_k": float(diffs.mean()), "outside_envelope_share": outside / diffs.size,
                       "split": list(splits[BACKOFF_SPLITS["limit_k"]]["test"])}

    # tank outlet: BAS outlet against the problem's outlet at the measured start and layer mean
    test = split(bas, BACKOFF_SPLITS["outlet_k"], splits)[1]
    res = []
    tes_days = models.tes.days(test)
    for d in tes_days:
        v = d["valid"]
        res.append(d["t_out_c"][v] - models.tes.operating_outlet_c(d["t0_c"], d["t_avg_c"][v]))
    if not res:
        raise InputError("measure_backoffs: no usable operating day in the TES test split")
    res = np.concatenate(res)
    q_out = float(np.quantile(res, quantile))
    info["outlet_k"] = {"raw": q_out, "n_days": len(tes_days), "n_steps": int(res.size),
                        "mean_k": float(res.mean()), "split": list(splits[BACKOFF_SPLITS["outlet_k"]]["test"])}

    source = (f"calibration data {bas.index[0].date()}..{bas.index[-1].date()} (BAS columns); test splits: "
              + ", ".join(f"{m} {k} {info[m]['split'][0]}..{info[m]['split'][1]}"
                          for m, k in BACKOFF_SPLITS.items()))
    backoffs = Backoffs(load_factor=max(1.0, q_load), limit_k=max(0.0, q_lim), outlet_k=max(0.0, q_out),
                        quantile=float(quantile), source=source)
    return backoffs, info


# ---------------------------------------------------------------------------------------------
# the cache
# ---------------------------------------------------------------------------------------------
def _sources_digest() -> str:
    files = sorted((_PKG / "surrogates").glob("*.py")) + sorted((_PKG / "formulation").glob("*.py"))
    files += [_PKG / "planning" / n for n in ("margins.py", "plan.py", "forecast.py", "config.py", "commissioning.py")]
    return files_digest(files + [_PKG / "data" / "plan_defaults.toml", Path(__file__)])


def calibration_key(weather: str = "seoul-tmyx", *, coil_form: str = "bspline",
                    quantile: float = 0.9) -> tuple[dict, str]:
    """The inputs of one calibration and their digest (the cache folder is ``surrogates_<key>``).

    Returns
    -------
    (dict, str)
        ``emulation`` (:func:`~tescharge.planning.datasets.emulation_key`'s inputs),
        ``emulation_key``, ``sources`` (digest of the surrogates', settings', profiles'
        and this module's sources), ``quantile``, ``coil_form``; and the 20-hex-digit key.
    """
    _check_args(coil_form, quantile)
    emu_args, emu_key = emulation_key(*summer_period(weather), weather=weather, commissioning=True)
    inputs = {"emulation": emu_args, "emulation_key": emu_key, "sources": _sources_digest(),
              "quantile": float(quantile), "coil_form": str(coil_form)}
    return inputs, hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:20]


def _check_args(coil_form, quantile):
    if coil_form not in COIL_FORMS:
        raise InputError(f"coil_form must be one of {COIL_FORMS}, got {coil_form!r}")
    if not isinstance(quantile, (int, float)) or not 0.5 <= float(quantile) < 1.0:
        raise InputError(f"quantile must be a number in [0.5, 1), got {quantile!r}")


def _complete(folder: Path) -> bool:
    return folder.is_dir() and all((folder / f).is_file() for f in CACHE_FILES)


def _load(folder: Path, coil_form: str, key: str) -> Submodels | None:
    """The cached Submodels, or None (logged) when the folder is absent, incomplete or unreadable."""
    if not folder.exists():
        return None
    missing = [f for f in CACHE_FILES if not (folder / f).is_file()]
    if missing:
        log.warning("cache folder %s lacks %s: rebuilding it", folder.name, missing)
        return None
    try:
        meta = json.loads((folder / "meta.json").read_text())
        if meta.get("key") != key:
            raise InputError(f"meta.json names key {meta.get('key')!r}")
        models = Submodels.load(folder, coil_form)
        if models.backoffs is None:
            raise InputError("no back-offs")
    except Exception as exc:  # noqa: BLE001 - any unreadable file means: rebuild
        log.warning("cache folder %s is unreadable (%s: %s): rebuilding it", folder.name, type(exc).__name__, exc)
        return None
    return models


def _write(folder: Path, fitted: dict, backoffs: Backoffs, meta: dict, building: dict) -> None:
    """Write the seven files under a temporary name, then rename the folder into place."""
    root = folder.parent
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f"{folder.name}.tmp-", dir=root))
    try:
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; the cache is an ordinary folder
        for name, fname in zip(MODEL_NAMES, MODEL_FILES):
            fitted[name].save(tmp / fname)
        (tmp / "backoffs.json").write_text(json.dumps(backoffs.as_dict(), indent=1))
        (tmp / "building.json").write_text(json.dumps(building, indent=1))
        (tmp / "meta.json").write_text(json.dumps(json_ready(meta), indent=1))
        try:
            os.rename(tmp, folder)
        except OSError:
            if _complete(folder):  # another process finished first: keep its folder
                log.info("cache folder %s appeared meanwhile: keeping it", folder.name)
                return
            # an incomplete folder holds the name: move it aside, then take the name
            trash = root / f"{folder.name}.broken-{os.getpid()}-{uuid.uuid4().hex[:8]}"
            try:
                os.rename(folder, trash)
            except FileNotFoundError:
                pass
            try:
                os.rename(tmp, folder)
            except OSError:
                if not _complete(folder):
                    raise
            shutil.rmtree(trash, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def clear_memo() -> None:
    """Forget the Submodels kept in this process (the disk cache stays)."""
    _MEMO.clear()


def calibrated_submodels(weather: str = "seoul-tmyx", *, coil_form: str = "bspline", use_cache: bool = True,
                         quantile: float = 0.9) -> Submodels:
    """The day-ahead problem's submodels calibrated on the emulated summer, with their back-offs.

    Parameters
    ----------
    weather : str
        Weather source of the emulated season (:func:`~tescharge.planning.datasets.emulated_season`:
        July-September under conventional 6 °C charging).
    coil_form : {"bspline", "sx", "cells"}
        Form of the coil limit's CasADi function (:attr:`Submodels.coil_form`); the ``limit_k``
        back-off is measured through it.
    use_cache : bool
        Read and write the calibrated models on disk (``surrogates_<key>`` under
        :func:`~tescharge.planning.datasets.cache_dir`) and keep them in memory. False fits
        afresh and stores nothing (the emulated data set keeps its own cache).
    quantile : float
        Quantile of the back-offs [-], in [0.5, 1) (:func:`measure_backoffs`).

    Returns
    -------
    Submodels
        ``humidity, zone_load, coil_limit`` (the smoothed limit), ``tes``, ``coil_form`` and
        ``backoffs`` (:class:`~tescharge.formulation.settings.Backoffs`, see
        :func:`measure_backoffs` for each margin). With the cache, the same arguments return
        the same object within a process.

    Raises
    ------
    ValueError
        Unknown ``coil_form``; ``quantile`` outside [0.5, 1).
    """
    inputs, key = calibration_key(weather, coil_form=coil_form, quantile=quantile)
    folder = cache_dir() / f"surrogates_{key}"
    if use_cache:
        if key in _MEMO:
            return _MEMO[key]
        t = time.perf_counter()
        models = _load(folder, coil_form, key)
        if models is not None:
            log.info("calibrated submodels loaded from cache %s in %.2f s", folder.name, time.perf_counter() - t)
            _MEMO[key] = models
            return models
    from ..progress import stage

    stage("calibrating the submodels on the emulated %s summer (%s)", weather,
          "not cached yet: a few minutes, once" if use_cache else "cache off")
    log.info("calibrating the submodels on %s (%s)", weather, "cache miss" if use_cache else "cache off")
    t_all = time.perf_counter()
    season = summer_period(weather)
    frame = emulated_season(*season, weather=weather, commissioning=True)
    fitted, seconds = fit_submodels(frame)
    models = Submodels(fitted["humidity"], fitted["zone_load"], fitted["smooth_coil"], fitted["tes"],
                       coil_form=coil_form, coil=fitted["coil"], tank_load=fitted["tank_load"],
                       plate_hx=fitted["plate_hx"], coil_inputs=fitted["coil_inputs"], charging=fitted["charging"],
                       optimal_start=fitted["optimal_start"])
    models.building_scale, building = fit_building_scale(models, frame)
    log.info("building scale (tank discharge / reference coil duty) %.3f", models.building_scale)
    t = time.perf_counter()
    submodel_backoffs, info = measure_backoffs(models, frame, quantile)
    info = {"submodel_backoffs": submodel_backoffs.as_dict(), **info}
    models.backoffs, info["conformal"] = conformal_backoffs(
        models, weather, period=margin_period_for(*season),
        not_before=pd.Timestamp(splits_for(*season)["tes"]["train"][1]) + pd.Timedelta(days=1))
    seconds["backoffs"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - t_all
    log.info("calibrated in %.1f s; back-offs %s", seconds["total"], models.backoffs)
    if use_cache:
        from .. import __version__

        meta = {"key": key, "inputs": inputs, "fit_s": seconds, "backoffs": info, "building": building,
                "version": __version__,
                "created": pd.Timestamp.now(tz="UTC").isoformat()}
        try:
            _write(folder, fitted, models.backoffs, meta, building)
        except OSError as exc:  # an unwritable cache costs the next call a fit, not this plan
            log.warning("could not write the cache folder %s (%s): continuing without it", folder, exc)
        _MEMO[key] = models
    return models

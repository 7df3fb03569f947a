"""Your own building: the submodels calibrated from its BAS export, saved in a models folder.

:func:`calibrate` is ``tescharge calibrate``: a BAS frame (:func:`~tescharge.planning.bas_import.read_bas`,
checked by :func:`~tescharge.planning.bas_import.check_bas`), the building's nameplate
(:func:`~tescharge.planning.nameplate.load_nameplate`) and, for the façade irradiance when the BAS has none, a
weather source. The four submodels, the tank's load, the plate exchanger and the charging limit are fitted as
for the virtual building (:func:`~tescharge.planning.calibration.fit_submodels`) on periods chosen from the
data: the shares of :data:`~tescharge.surrogates.data.SPLIT_FRACTIONS` of its days, or the user's ``train``
and ``test`` date ranges for every submodel. The robust mode's margins are the test period's forecast-error
quantiles (:func:`~tescharge.planning.calibration.measure_backoffs`): the closed-loop margin of the virtual
building (:mod:`tescharge.planning.margins`) needs a plant to run plans on, which a real building's data does
not give.

:func:`load_models` reads the folder back for ``tescharge plan --models``.

Folder layout: the model files of :data:`~tescharge.planning.calibration.MODEL_FILES`, ``building.json``,
``backoffs.json``, ``nameplate.json`` and ``meta.json`` (inputs with the BAS file's digest, periods, every
repair of the checks, fit figures and times, the package version).
"""
from __future__ import annotations

import hashlib
import json
import logging
import time
from pathlib import Path

import pandas as pd

from ..formulation.profiles import Submodels
from ..reporting import json_ready
from ..surrogates.data import SPLIT_FRACTIONS, splits_for
from .bas_import import FACADE_COLUMNS, BASError, check_bas, read_bas
from .nameplate import Nameplate, load_nameplate

log = logging.getLogger("tescharge.planning")

META_FILE = "meta.json"
NAMEPLATE_FILE = "nameplate.json"


def _facades(frame: pd.DataFrame, weather, plate: Nameplate, notes: list) -> pd.DataFrame:
    """Fill the façade irradiance a BAS lacks: from the weather source over the BAS period, else from a
    ``ghi_wm2`` column (Erbs split at the site of the nameplate)."""
    missing = [c for c in FACADE_COLUMNS if c not in frame.columns or frame[c].isna().all()]
    if not missing:
        return frame
    from ..weather import facade_from_ghi, load_weather

    if weather is not None:
        first, last = str(frame.index[0].date()), str(frame.index[-1].date())
        w = load_weather(weather, step_min=5, start=first, end=last)
        for c in FACADE_COLUMNS:
            frame[c] = w[c].reindex(frame.index).to_numpy(float)
        notes.append(f"façade irradiance {', '.join(FACADE_COLUMNS)} from the weather {weather!r}")
    elif "ghi_wm2" in frame.columns:
        poa = facade_from_ghi(frame.index, frame["ghi_wm2"].to_numpy(float), plate.latitude_deg,
                              plate.longitude_deg, plate.altitude_m)
        for c in FACADE_COLUMNS:
            frame[c] = poa[c].to_numpy(float)
        notes.append("façade irradiance from the BAS's ghi_wm2 (Erbs split, Perez sky) at the nameplate's site")
    else:
        raise BASError(f"no façade irradiance ({', '.join(missing)}) and no ghi_wm2 in the BAS data: give a "
                       f"weather source (--weather) that covers {frame.index[0].date()}..{frame.index[-1].date()}")
    return frame


def _splits(frame: pd.DataFrame, train, test) -> dict:
    if (train is None) != (test is None):
        raise BASError("give both train and test date ranges, or neither (the shares of the data are then used)")
    first, last = str(frame.index[0].date()), str(frame.index[-1].date())
    if train is None:
        return splits_for(first, last)
    rng = {}
    for name, r in (("train", train), ("test", test)):
        try:
            a, b = (pd.Timestamp(x).date() for x in r)
        except (TypeError, ValueError):
            raise BASError(f"--{name} must be two dates FIRST,LAST; got {r!r}") from None
        if b < a:
            raise BASError(f"--{name} {a}..{b}: the last day is before the first")
        if a < pd.Timestamp(first).date() or b > pd.Timestamp(last).date():
            raise BASError(f"--{name} {a}..{b} lies outside the BAS data's {first}..{last}")
        rng[name] = (str(a), str(b))
    if not (pd.Timestamp(rng["test"][0]) > pd.Timestamp(rng["train"][1])
            or pd.Timestamp(rng["test"][1]) < pd.Timestamp(rng["train"][0])):
        raise BASError(f"--train {rng['train'][0]}..{rng['train'][1]} and --test {rng['test'][0]}..{rng['test'][1]} "
                       f"overlap: the test days must be days the models were not fitted on")
    return {m: dict(rng) for m in SPLIT_FRACTIONS}


def calibrate(frame, weather=None, *, building=None, train=None, test=None, out=None, quantile: float = 0.9,
              coil_form: str = "bspline") -> Submodels:
    """Calibrate the submodels from a building's BAS data and (optionally) write them to a models folder.

    Parameters
    ----------
    frame : DataFrame or path
        BAS data in the schema of :mod:`tescharge.planning.bas_import` (``tescharge schema``), or the path
        of a CSV or Parquet file of it. An emulated season is valid input (its ``true_`` columns are dropped).
    weather : str, optional
        A :func:`tescharge.weather.load_weather` source over the BAS period, for the façade irradiance when
        the BAS has no ``poa_*_wm2`` columns (else they come from its ``ghi_wm2``).
    building : path or Nameplate, optional
        The building's nameplate (TOML, as ``tescharge/data/building_example.toml``); default the example,
        tescharge's virtual building.
    train, test : (date, date), optional
        Inclusive day ranges every submodel is fitted and tested on; default the shares of
        :data:`~tescharge.surrogates.data.SPLIT_FRACTIONS` of the data's days.
    out : path, optional
        The models folder to write (created; files replaced).
    quantile : float
        Quantile of the robust margins [-], in [0.5, 1).
    coil_form : {"bspline", "sx", "cells"}
        Form of the coil limit's CasADi function.

    Returns
    -------
    Submodels
        Fitted, with ``backoffs``; ``.meta`` holds what ``meta.json`` holds.

    Raises
    ------
    BASError
        The checks of :func:`~tescharge.planning.bas_import.check_bas`, bad periods, no façade irradiance.
    ConfigError
        A bad nameplate file.
    """
    from .. import __version__
    from ..surrogates import tes as tes_mod
    from .calibration import _check_args, fit_building_scale, fit_submodels, measure_backoffs

    _check_args(coil_form, quantile)
    t_all = time.perf_counter()
    source = {"kind": "frame"}
    if isinstance(frame, (str, Path)):
        path = Path(frame)
        source = {"kind": "file", "file": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()
                  if path.is_file() else None}
        frame = read_bas(path)
    plate = building if isinstance(building, Nameplate) else load_nameplate(building)
    from ..progress import stage

    stage("checking the BAS data (%d rows)", len(frame))
    import pvlib

    from ..psychrometrics import CP_WATER_KJ_PER_KGK, WATER_DENSITY_KG_M3

    bas, report = check_bas(frame, p_oa_pa=float(pvlib.atmosphere.alt2pres(plate.altitude_m)),
                            tank_capacity_kj_per_k=plate.volume_m3 * WATER_DENSITY_KG_M3 * CP_WATER_KJ_PER_KGK)
    bas = _facades(bas, weather, plate, report["notes"])
    splits = _splits(bas, train, test)
    log.info("calibrating on %s..%s (%d operating days): %s", *report["period"], report["operating_days"],
             "; ".join(report["notes"]) or "no repairs")
    fitted, seconds = fit_submodels(bas, splits, tes=tes_mod.TESModel(volume_m3=plate.volume_m3))
    models = Submodels(fitted["humidity"], fitted["zone_load"], fitted["smooth_coil"], fitted["tes"],
                       coil_form=coil_form, coil=fitted["coil"], tank_load=fitted["tank_load"],
                       plate_hx=fitted["plate_hx"], coil_inputs=fitted["coil_inputs"], charging=fitted["charging"],
                       optimal_start=fitted["optimal_start"])
    models.building_scale, building_info = fit_building_scale(models, bas, splits=splits)
    t = time.perf_counter()
    models.backoffs, backoff_info = measure_backoffs(models, bas, quantile, splits=splits)
    seconds["backoffs"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - t_all
    fit = {"tank_load": getattr(fitted["tank_load"], "fit_info_", None),
           "outdoor_air_fraction": getattr(fitted["coil_inputs"], "oa_fraction_", None),
           "tes_outlet_form": getattr(fitted["tes"], "outlet_form", None)}
    meta = {"source": source, "weather": None if weather is None else str(weather), "checks": report,
            "splits": splits, "backoffs": {"values": models.backoffs.as_dict(), **backoff_info},
            "building": building_info, "fit": fit, "fit_s": seconds, "nameplate": plate.as_dict(),
            "quantile": float(quantile), "coil_form": coil_form, "version": __version__,
            "created": pd.Timestamp.now(tz="UTC").isoformat()}
    models.meta = meta
    models.nameplate = plate
    if out is not None:
        write_models(out, fitted, models, meta, building_info, plate)
    log.info("calibrated in %.1f s; back-offs %s", seconds["total"], models.backoffs)
    return models


def write_models(out, fitted: dict, models: Submodels, meta: dict, building: dict, plate: Nameplate) -> Path:
    """Write a models folder (module docstring); returns its path."""
    from .calibration import MODEL_FILES, MODEL_NAMES

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, fname in zip(MODEL_NAMES, MODEL_FILES):
        fitted[name].save(out / fname)
    (out / "backoffs.json").write_text(json.dumps(models.backoffs.as_dict(), indent=1))
    (out / "building.json").write_text(json.dumps(json_ready(building), indent=1))
    (out / NAMEPLATE_FILE).write_text(json.dumps(plate.as_dict(), indent=1))
    (out / META_FILE).write_text(json.dumps(json_ready(meta), indent=1))
    return out


def load_models(folder, coil_form: str | None = None) -> Submodels:
    """The Submodels of a models folder written by :func:`calibrate` (``tescharge calibrate --out``).

    Raises
    ------
    BASError
        The folder or one of its files is missing or unreadable (named).
    """
    from .calibration import MODEL_FILES

    folder = Path(folder)
    if not folder.is_dir():
        raise BASError(f"models folder not found: {folder} (write one with `tescharge calibrate --out {folder}`)")
    missing = [f for f in MODEL_FILES + ("backoffs.json", "building.json", NAMEPLATE_FILE) if not (folder / f).is_file()]
    if missing:
        raise BASError(f"models folder {folder} lacks {missing}; calibrate again with `tescharge calibrate`")
    meta = {}
    if (folder / META_FILE).is_file():
        meta = json.loads((folder / META_FILE).read_text())
    try:
        models = Submodels.load(folder, coil_form or meta.get("coil_form", "bspline"))
        plate = Nameplate.from_dict(json.loads((folder / NAMEPLATE_FILE).read_text()))
    except Exception as exc:  # noqa: BLE001 - any unreadable file: name the folder
        raise BASError(f"models folder {folder} is unreadable ({type(exc).__name__}: {exc}); calibrate again") from None
    models.meta = meta
    models.nameplate = plate
    return models

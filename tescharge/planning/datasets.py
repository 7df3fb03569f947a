"""Emulated BAS data sets, cached on disk and rebuilt when their inputs change.

The cache key is the emulation's arguments and a digest of the emulator's and
the weather reader's source files and data, so a change in the building
rebuilds the data.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import pandas as pd

log = logging.getLogger("tescharge.planning.datasets")

_PKG = Path(__file__).resolve().parents[1]


def cache_dir() -> Path:
    """Cache folder: ``$TESCHARGE_CACHE_DIR`` or ``~/.cache/tescharge``."""
    return Path(os.environ.get("TESCHARGE_CACHE_DIR", Path.home() / ".cache" / "tescharge"))


def files_digest(files) -> str:
    """A 16-hex-digit digest of package files (their paths inside the package and their bytes): what the caches
    and the study records are keyed on, so a change in the code behind them rebuilds them."""
    h = hashlib.sha256()
    for f in files:
        f = Path(f).resolve()
        h.update(str(f.relative_to(_PKG)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _source_digest() -> str:
    files = sorted((_PKG / "emulator").glob("*.py")) + [_PKG / "weather.py", _PKG / "psychrometrics.py"]
    return files_digest(files + sorted((_PKG / "data" / "weather").glob("*")))


def weather_file_digest(weather) -> str:
    """A digest of a weather source's bytes when it is a file of the user's (``""`` for the package's named
    sources, whose files the source digest covers): a cache keyed on it is rebuilt when the file is edited in
    place, not only when its path changes."""
    from ..weather import PVLIB_CLIMATES, SOURCES

    if isinstance(weather, str) and (weather in SOURCES or weather.lower() in PVLIB_CLIMATES):
        return ""
    path = Path(weather)
    if not path.is_file():
        return ""  # the reader names the missing file
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def summer_period(weather="seoul-tmyx") -> tuple[str, str]:
    """July-September of the weather's summer, the emulated calibration season: of
    :data:`~tescharge.weather.DEFAULT_TMY_YEAR` for a typical year (which serves any year), of the last year
    whose July-September the file covers for an actual-year file (2018 for ``"seoul-2018"``)."""
    from ..weather import DEFAULT_TMY_YEAR, WeatherError, weather_period

    t0, t1, typical = weather_period(weather)
    if typical:
        year = DEFAULT_TMY_YEAR
    else:
        years = [y for y in range(t0.year, t1.year + 1)
                 if t0 <= pd.Timestamp(f"{y}-07-01", tz=t0.tz) and pd.Timestamp(f"{y}-10-01", tz=t0.tz) <= t1]
        if not years:
            raise WeatherError(f"{weather}: the file ({t0:%Y-%m-%d} to {t1:%Y-%m-%d}) holds no whole July-September "
                               f"to emulate a calibration season on")
        year = years[-1]
    return f"{year}-07-01", f"{year}-09-30"


def emulation_key(start: str = "2025-07-01", end: str = "2025-09-30", *, weather: str = "seoul-tmyx",
                  charge_setpoint_c: float = 6.0, seed: int = 0, spinup_days: int = 7,
                  commissioning: bool = False) -> tuple[dict, str]:
    """The inputs of one emulated data set and their digest (the cache key of :func:`emulated_season`).

    Returns
    -------
    (dict, str)
        The arguments with the emulator/weather source digest under ``"src"`` (for a weather file of the
        user's, with the digest of its bytes: :func:`weather_file_digest`), and the 20-hex-digit key.
    """
    args = {"start": str(start), "end": str(end), "weather": str(weather), "charge": float(charge_setpoint_c),
            "seed": int(seed), "spinup": int(spinup_days), "src": _source_digest() + weather_file_digest(weather)}
    if commissioning:
        from .commissioning import COMMISSIONING

        args["commissioning"] = dict(COMMISSIONING)
        args["src"] += files_digest([_PKG / "planning" / "commissioning.py"])
    return args, hashlib.sha256(json.dumps(args, sort_keys=True).encode()).hexdigest()[:20]


def emulated_season(start: str = "2025-07-01", end: str = "2025-09-30", *, weather: str = "seoul-tmyx",
                    charge_setpoint_c: float = 6.0, seed: int = 0, spinup_days: int = 7,
                    use_cache: bool = True, commissioning: bool = False) -> pd.DataFrame:
    """The emulator's 5-min frame (BAS points, weather, truths) over ``start``..``end``.

    Default: July-September of the Seoul typical year under conventional 6 C charging,
    the paper's summer data. Cached as Parquet under :func:`cache_dir`, keyed by
    :func:`emulation_key`.

    ``commissioning=True``: the season with the commissioning test of warm charges
    (:mod:`tescharge.planning.commissioning`, design :data:`~tescharge.planning.commissioning.COMMISSIONING`)
    in it, the other days at ``charge_setpoint_c``: the data the plans are calibrated on.
    """
    from ..emulator import emulate_period

    _, key = emulation_key(start, end, weather=weather, charge_setpoint_c=charge_setpoint_c, seed=seed,
                           spinup_days=spinup_days, commissioning=commissioning)
    path = cache_dir() / f"emulation_{key}.parquet"
    if use_cache and path.exists():
        try:
            return pd.read_parquet(path)
        except Exception as exc:  # noqa: BLE001 - a truncated or corrupted file of any kind: rebuild it
            log.warning("cached emulation %s is unreadable (%s: %s): emulating again", path.name,
                        type(exc).__name__, exc)
    from ..progress import stage

    stage("emulating %s..%s on %s%s (not cached yet: about %d s)", start, end, weather,
          " with the commissioning test" if commissioning else "", max(5, round(0.45 * (
              (pd.Timestamp(end) - pd.Timestamp(start)).days + 1 + int(spinup_days)))))
    log.info("emulating %s..%s on %s (cache miss)", start, end, weather)
    charges = charge_setpoint_c
    if commissioning:
        from ..emulator.schedule import working_days
        from .commissioning import COMMISSIONING, commissioning_charges

        first, last = pd.Timestamp(start).date(), pd.Timestamp(end).date()
        spin = first - pd.Timedelta(days=int(spinup_days))
        charges = commissioning_charges(first, last, conventional_c=charge_setpoint_c,
                                        working_day=lambda d: bool(working_days(pd.DatetimeIndex([d]))[0]),
                                        **COMMISSIONING)
        charges.update({spin + pd.Timedelta(days=i): float(charge_setpoint_c) for i in range(int(spinup_days))})
    frame = emulate_period(weather, start, end, charges, seed=seed, spinup_days=spinup_days).bas
    if use_cache:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            frame.to_parquet(tmp)
            tmp.replace(path)
        except OSError as exc:  # an unwritable cache folder costs the next call an emulation, not this one
            log.warning("could not write the emulation cache %s (%s): continuing without it", path, exc)
    return frame

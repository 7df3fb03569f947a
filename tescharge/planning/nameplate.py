"""A building's nameplate: what the modeller knows of the plant before any data is fitted.

Read from a TOML file (:func:`load_nameplate`); the shipped example, ``tescharge/data/building_example.toml``
(:data:`EXAMPLE_FILE`), is tescharge's virtual building. A user copies it and enters their own building's
site, AHU, coil, tank and schedule. Every key is optional (a missing one takes the example's value); an unknown
key, a value that is not a number or one outside its physical range (:data:`RANGES`) is refused with the file
and key named.

What each part feeds:

* ``site``: the façade irradiance of a forecast given as GHI (:func:`tescharge.weather.facade_irradiance`), the
  standard pressure of a BAS without ``p_oa_pa``, the public holidays of the schedule;
* ``ahu.supply_air_m3h``: the tank-load model's outdoor-air terms and the coil-limit inputs;
  ``ahu.floors_served``: recorded (the tank-load model fits the building's multiple from the BAS);
* ``tank.volume_m3``: the TES energy balance;
* ``coil``: recorded in ``meta.json`` (the hybrid coil's conductance is fitted from the BAS);
* ``schedule``: the forecast's occupied hours and setpoint, and the charging window of ``setpoint.csv``.
"""
from __future__ import annotations

import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from .config import ConfigError

EXAMPLE_FILE = Path(__file__).resolve().parents[1] / "data" / "building_example.toml"
"""The shipped nameplate: tescharge's virtual building."""

RANGES = {
    "latitude_deg": (-90.0, 90.0), "longitude_deg": (-180.0, 180.0), "altitude_m": (-500.0, 6000.0),
    "supply_air_m3h": (100.0, 1e6), "floors_served": (0.1, 500.0),
    "rated_capacity_kw": (1.0, 1e5), "rated_water_kgh": (10.0, 1e7), "rated_water_in_c": (0.0, 20.0),
    "rated_water_out_c": (1.0, 30.0), "volume_m3": (0.5, 1e6),
    "occupied_start_hour": (0.0, 24.0), "occupied_stop_hour": (0.0, 24.0), "setpoint_c": (15.0, 32.0),
    "charge_start_hour": (0.0, 24.0), "charge_end_hour": (0.0, 24.0),
}
"""Physical range of every numeric key ``[lo, hi]``."""


@dataclass(frozen=True)
class Nameplate:
    """A building's nameplate (the keys of :data:`EXAMPLE_FILE`, units in their names)."""

    name: str
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    holidays: str
    supply_air_m3h: float
    floors_served: float
    rated_capacity_kw: float
    rated_water_kgh: float
    rated_water_in_c: float
    rated_water_out_c: float
    volume_m3: float
    occupied_start_hour: float
    occupied_stop_hour: float
    setpoint_c: float
    charge_start_hour: float
    charge_end_hour: float

    @property
    def supply_air_kgs(self) -> float:
        """Supply air mass flow with the fan on [kg/s] (at 1.2 kg/m3)."""
        from ..surrogates.data import AIR_DENSITY_KG_M3

        return self.supply_air_m3h * AIR_DENSITY_KG_M3 / 3600.0

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Nameplate:
        return cls(**{f.name: d[f.name] for f in fields(cls)})


SECTIONS = {"site": ("name", "latitude_deg", "longitude_deg", "altitude_m", "holidays"),
            "ahu": ("supply_air_m3h", "floors_served"),
            "coil": ("rated_capacity_kw", "rated_water_kgh", "rated_water_in_c", "rated_water_out_c"),
            "tank": ("volume_m3",),
            "schedule": ("occupied_start_hour", "occupied_stop_hour", "setpoint_c", "charge_start_hour",
                         "charge_end_hour")}
"""The TOML tables and their keys."""


def _read(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"building file not found: {path}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not a valid TOML file ({exc})") from None


def load_nameplate(path=None) -> Nameplate:
    """The nameplate of ``path`` (a TOML file as :data:`EXAMPLE_FILE`), the example's for missing keys.

    Raises
    ------
    ConfigError
        A missing or malformed file, an unknown table or key, a value of the wrong type or outside
        :data:`RANGES` (file and key named).
    """
    values = {k: v for sec, keys in _read(EXAMPLE_FILE).items() for k, v in keys.items()}
    if path is not None:
        path = Path(path)
        doc = _read(path)
        for sec, table in doc.items():
            if sec not in SECTIONS or not isinstance(table, dict):
                raise ConfigError(f"{path}: unknown table [{sec}]; known: {', '.join(SECTIONS)}")
            for k, v in table.items():
                if k not in SECTIONS[sec]:
                    raise ConfigError(f"{path}: unknown key {sec}.{k}; [{sec}] holds {', '.join(SECTIONS[sec])}")
                values[k] = v
    where = path or EXAMPLE_FILE
    sec_of = {k: s for s, keys in SECTIONS.items() for k in keys}
    for k, (lo, hi) in RANGES.items():
        v = values[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"{where}: {sec_of[k]}.{k} must be a number, got {v!r}")
        if not lo <= float(v) <= hi:
            raise ConfigError(f"{where}: {sec_of[k]}.{k} = {v} is outside its range [{lo:g}, {hi:g}]")
        values[k] = float(v)
    for k in ("name", "holidays"):
        if not isinstance(values[k], str):
            raise ConfigError(f"{where}: site.{k} must be a string, got {values[k]!r}")
    try:
        import holidays

        holidays.country_holidays(values["holidays"], years=[2025])
    except (NotImplementedError, KeyError):
        raise ConfigError(f"{where}: site.holidays = {values['holidays']!r} is not a country the holidays package "
                          f"knows (use an ISO 3166 code such as 'KR')") from None
    if values["occupied_stop_hour"] <= values["occupied_start_hour"]:
        raise ConfigError(f"{where}: schedule.occupied_stop_hour must be after occupied_start_hour")
    return Nameplate(**values)

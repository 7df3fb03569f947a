"""The planning configuration: a TOML file of defaults with dotted keys, overridden key by key.

``tescharge/data/plan_defaults.toml`` holds every key with its default and unit; a user's
file (``--config FILE``) and ``--set section.key=value`` override it. An unknown key or a
value of the wrong kind is refused with a :class:`ConfigError` that names the key, the
value and where it came from.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..errors import TeschargeError
from ..formulation.settings import Backoffs, Settings

DEFAULTS_FILE = "plan_defaults.toml"

SETTINGS_KEYS = {
    "building.load_scale": "load_scale", "tes.volume_m3": "volume_m3", "coil.ua_scale": "ua_scale",
    "coil.shr": "shr", "comfort.lower_k": "comfort_lower_k", "comfort.upper_k": "comfort_upper_k",
    "forecast.oa_bias_k": "oa_bias_k",
}
"""Configuration keys that are the NLP's swept :class:`~tescharge.formulation.settings.Settings`."""

CHOICES = {"forecast.error": ("perfect", "realistic"), "solver.fallback": ("bisection", "none"),
           "infeasible.charge": ("keep_reference", "reference", "coldest", "none")}

MARGIN_SCALE_RANGE = (0.0, 3.0)
"""The range of ``robust.margin_scale`` [-]."""


class ConfigError(TeschargeError, ValueError):
    """A configuration key or value that cannot be used."""


def _flatten(tree: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def defaults() -> dict:
    """The packaged defaults as ``{"section.key": value}``."""
    text = resources.files("tescharge").joinpath("data", DEFAULTS_FILE).read_text(encoding="utf-8")
    return _flatten(tomllib.loads(text))


def _coerce(key: str, value, default, where: str):
    """``value`` as the kind of ``default``; strings (from ``--set``) are parsed."""
    kind = type(default)
    if isinstance(value, str) and kind is not str:
        text = value.strip()
        try:
            value = int(text) if kind is int else float(text)
        except ValueError:
            raise ConfigError(f"{where}: {key} must be a {kind.__name__}, got {value!r}") from None
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    if type(value) is not kind:
        raise ConfigError(f"{where}: {key} must be a {kind.__name__}, got {value!r}")
    if key in CHOICES and value not in CHOICES[key]:
        raise ConfigError(f"{where}: {key} must be one of {CHOICES[key]}, got {value!r}")
    return value


@dataclass(frozen=True)
class PlanConfig:
    """A complete, checked configuration (``values``: ``{"section.key": value}``)."""

    values: dict

    def __getitem__(self, key: str):
        return self.values[key]

    def settings(self) -> Settings:
        """The swept quantities (raises :class:`ConfigError` naming the key of a bad value)."""
        kw = {name: self.values[key] for key, name in SETTINGS_KEYS.items()}
        try:
            return Settings(**kw)
        except ValueError as exc:
            name = str(exc).split()[0].removeprefix("Settings.")
            key = next((k for k, v in SETTINGS_KEYS.items() if v == name), name)
            raise ConfigError(f"{key}: {exc}") from None

    def robust_backoffs(self, models) -> Backoffs:
        """The robust mode's margins: the calibration's (``models.backoffs``; none if it has
        none) scaled by ``robust.margin_scale`` (:meth:`Backoffs.scaled`)."""
        base = getattr(models, "backoffs", None) or Backoffs()
        return base.scaled(float(self.values["robust.margin_scale"]))

    @property
    def step_min(self) -> int:
        return int(self.values["horizon.step_min"])


def load_config(path=None, overrides=None, *, presets=None) -> PlanConfig:
    """Defaults, then the file at ``path`` (TOML), then ``presets``, then ``overrides``.

    Parameters
    ----------
    path : str or Path, optional
        A TOML file with any subset of the default keys.
    overrides : mapping or sequence of "key=value", optional
        Dotted keys (``comfort.upper_k``); sequence items come from ``--set``.
    presets : mapping, optional
        Keys a caller sets before the user's overrides (e.g. a quick run's coarser step), which the
        overrides still win over.
    """
    base = defaults()
    values = dict(base)
    if path is not None:
        p = Path(path)
        try:
            tree = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"config file {p} does not exist") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"config file {p} is not valid TOML: {exc}") from None
        for key, v in _flatten(tree).items():
            values[key] = _check(key, v, base, f"config file {p}")
    items = [(k, v, "presets") for k, v in (presets or {}).items()]
    if isinstance(overrides, dict):
        items += [(k, v, "overrides") for k, v in overrides.items()]
    elif overrides:
        for text in overrides:
            if "=" not in text:
                raise ConfigError(f"--set {text!r}: expected key=value, e.g. comfort.upper_k=1.0")
            k, v = text.split("=", 1)
            items.append((k.strip(), v, "--set"))
    for key, v, where in items:
        values[key] = _check(key, v, base, where)
    cfg = PlanConfig(values)
    cfg.settings()
    if not 1 <= values["robust.scenarios"] <= 50:
        raise ConfigError(f"robust.scenarios must lie in 1..50, got {values['robust.scenarios']}")
    lo, hi = MARGIN_SCALE_RANGE
    if not lo <= values["robust.margin_scale"] <= hi:
        raise ConfigError(f"robust.margin_scale must lie in {lo:g}..{hi:g} (a multiple of the calibrated "
                          f"back-offs), got {values['robust.margin_scale']}")
    if not 5.0 <= values["infeasible.reference_c"] <= 13.0:
        raise ConfigError(f"infeasible.reference_c must lie in 5..13 °C (the tank's charge range), got "
                          f"{values['infeasible.reference_c']}")
    if not 0.0 <= values["infeasible.max_warming_k"] <= 8.0:
        raise ConfigError(f"infeasible.max_warming_k must lie in 0..8 K, got {values['infeasible.max_warming_k']}")
    step = values["horizon.step_min"]
    if step <= 0 or step % 5:
        raise ConfigError(f"horizon.step_min must be a positive multiple of 5 min (the submodels' step), got {step}")
    return cfg


def _check(key, value, base, where):
    if key not in base:
        raise ConfigError(f"{where}: unknown key {key!r}; known keys: {', '.join(sorted(base))}")
    return _coerce(key, value, base[key], where)

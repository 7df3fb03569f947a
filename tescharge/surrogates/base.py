"""The contract every submodel follows (after scikit-learn and IDAES surrogates).

* ``__init__`` stores hyper-parameters only; ``fit(frame)`` returns ``self``;
  fitted attributes end in ``_``;
* ``input_bounds_``: the training envelope, ``{input name: (low, high)}``;
* ``predict(frame)`` returns a DataFrame on the rows of ``frame`` it predicts, its columns named with
  their units (``t_out_c``, ``q_req_kw``);
* ``casadi_function()`` returns what the day-ahead problem embeds of the model, a ``casadi.Function``
  with named inputs and outputs (the four submodels of the paper: humidity, zone load, coil limit,
  TES; a model that only feeds another, such as the hybrid coil the limit is fitted to, has none);
* ``save(path)`` / ``load(path)``: one plain JSON file; an XGBoost booster is
  embedded in XGBoost's own JSON model format (no pickle anywhere).

Subclasses list their hyper-parameters in ``_params`` and their fitted
attributes in ``_fitted`` (numbers, lists, dicts, numpy arrays); boosters go in
``_boosters``.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..errors import InputError, TeschargeError

FORMAT_VERSION = 1


class NotFittedError(TeschargeError, RuntimeError):
    """A submodel was used before ``fit`` (or ``load``)."""


def _to_jsonable(value):
    if isinstance(value, np.ndarray):
        return {"__ndarray__": value.tolist(), "dtype": str(value.dtype)}
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_jsonable(v) for v in value]
    return value


def _from_jsonable(value):
    if isinstance(value, dict):
        if "__ndarray__" in value:
            return np.asarray(value["__ndarray__"], dtype=value["dtype"])
        return {k: _from_jsonable(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_from_jsonable(v) for v in value]
    return value


class Surrogate:
    """Base of the four submodels."""

    _params: ClassVar[tuple[str, ...]] = ()
    _fitted: ClassVar[tuple[str, ...]] = ()
    _boosters: ClassVar[tuple[str, ...]] = ()

    def get_params(self) -> dict:
        return {name: getattr(self, name) for name in self._params}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    @property
    def is_fitted(self) -> bool:
        return all(hasattr(self, name) for name in self._fitted + self._boosters)

    def _check_fitted(self) -> None:
        if not self.is_fitted:
            raise NotFittedError(f"{type(self).__name__} is not fitted: call fit(frame) or load(path) first")

    def save(self, path) -> Path:
        """Write hyper-parameters and fitted state to one JSON file."""
        self._check_fitted()
        path = Path(path)
        doc = {
            "model": type(self).__name__,
            "format_version": FORMAT_VERSION,
            "params": _to_jsonable(self.get_params()),
            "fitted": {name: _to_jsonable(getattr(self, name)) for name in self._fitted},
            "boosters": {name: json.loads(bytes(getattr(self, name).save_raw(raw_format="json")))
                         for name in self._boosters},
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc))
        return path

    @classmethod
    def load(cls, path):
        """Rebuild a fitted submodel written by :meth:`save`."""
        path = Path(path)
        doc = json.loads(path.read_text())
        if doc.get("model") != cls.__name__:
            raise InputError(f"{path}: holds a {doc.get('model')!r} model, not {cls.__name__}")
        if doc.get("format_version") != FORMAT_VERSION:
            raise InputError(f"{path}: format version {doc.get('format_version')} is not {FORMAT_VERSION}")
        obj = cls(**_from_jsonable(doc["params"]))
        for name, value in doc["fitted"].items():
            value = _from_jsonable(value)
            if name == "input_bounds_":  # JSON has no tuples: restore (low, high) pairs
                value = {k: tuple(v) for k, v in value.items()}
            setattr(obj, name, value)
        if doc["boosters"]:
            import xgboost as xgb

            for name, model in doc["boosters"].items():
                booster = xgb.Booster()
                booster.load_model(bytearray(json.dumps(model).encode()))
                setattr(obj, name, booster)
        return obj


def bounds_of(frame, columns) -> dict:
    """``{column: (min, max)}`` over the finite values of ``frame`` (the training envelope)."""
    out = {}
    for c in columns:
        v = np.asarray(frame[c], float)
        v = v[np.isfinite(v)]
        out[c] = (float(v.min()), float(v.max())) if v.size else (float("nan"), float("nan"))
    return out

r"""The AHUs' optimal start, from what the BAS records: how long before occupancy the fans start.

A BAS with optimal start runs the AHUs before the occupied mode so that the rooms are at the
setpoint when the occupants arrive. The day-ahead forecast knows only the occupancy schedule; with
the fans off until it begins, the zone-load model would have the room float up overnight and pull
it down in the first minutes of operation, and the coil limit of those steps (a large duty on
warm return air) would be far colder than the plant ever needs. So the start is modelled the way
such controllers decide it (a recovery rate over the temperature the room must lose): on a working
morning the fans start at the first step at which

.. math:: \frac{T_{room}(t) - T_{set} - b}{r} \ge t_{occ} - t,

the time left to the occupied start [h], and never more than the longest lead the record shows. After a
day without operation (a weekend, a holiday) the building has warmed for longer than the zone-load
model's overnight run sees, so such a morning starts at least as early as the median lead of the
record's mornings after a break.
``r`` [K/h] and ``b`` [K] are fitted by least squares on the record's mornings: per working day
the lead :math:`t_{occ} - t_{start}` against the room temperature when the fans started
(the return air of the step before, fans off), on the days whose lead lies strictly between zero
and the longest. A record without an ``occupied_on`` column, or with fewer than
:data:`MIN_DAYS` such mornings, gives a model that starts the fans at occupancy (no optimal start).

:meth:`OptimalStartModel.schedule` turns a forecast day (its ``fan_on`` is the occupancy schedule)
into the one the plant will run: ``occupied_on`` keeps the schedule, ``fan_on`` starts at the
predicted time, with the room from the zone-load model run with the fans off. A frame that already
records ``occupied_on`` is a BAS record of what the fans did and is returned as it is.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import InputError
from .base import Surrogate
from .data import require_columns

FIT_COLUMNS = ("fan_on", "occupied_on", "t_ra_c", "t_set_c")
"""BAS columns :meth:`OptimalStartModel.fit` reads."""
MIN_DAYS = 5
"""Mornings with a lead strictly between zero and the longest that the fit needs [-]."""


def morning_leads(frame: pd.DataFrame) -> pd.DataFrame:
    """Per working day of a BAS record: the occupied start, the fans' start before it, the lead [h] and the
    room temperature and setpoint when the fans started [°C].

    Returns
    -------
    DataFrame
        Indexed by date: ``occupied_start``, ``fan_start``, ``lead_h``, ``t_room_c`` (the return air of the
        step before the fans started; at the occupied start when they started with it), ``t_set_c`` (at the
        occupied start) and ``after_break`` (the calendar day before is in the record and has no occupied step).
    """
    require_columns(frame, FIT_COLUMNS, "OptimalStartModel.fit")
    fan = frame["fan_on"].to_numpy(float) > 0.5
    occ = frame["occupied_on"].to_numpy(float) > 0.5
    t_ra = frame["t_ra_c"].to_numpy(float)
    t_set = frame["t_set_c"].to_numpy(float)
    idx = frame.index
    step_h = pd.Timedelta(idx[1] - idx[0]).total_seconds() / 3600.0 if len(idx) > 1 else np.nan
    rows = {}
    days = np.asarray(idx.normalize())
    occupied_days = {pd.Timestamp(d).date() for d in pd.unique(days[occ])}
    seen = {pd.Timestamp(d).date() for d in pd.unique(days)}
    for day in pd.unique(days):
        pos = np.flatnonzero(days == day)
        o = pos[occ[pos]]
        if not o.size:
            continue
        prev = (pd.Timestamp(day) - pd.Timedelta(days=1)).date()
        i_occ = o[0]
        i = i_occ
        while i - 1 >= pos[0] and fan[i - 1] and not occ[i - 1]:
            i -= 1
        before = i - 1 if i - 1 >= pos[0] else i
        rows[pd.Timestamp(day).date()] = {
            "occupied_start": idx[i_occ], "fan_start": idx[i], "lead_h": (i_occ - i) * step_h,
            "t_room_c": float(t_ra[before]), "t_set_c": float(t_set[i_occ]),
            "after_break": bool(prev in seen and prev not in occupied_days)}
    return pd.DataFrame.from_dict(rows, orient="index")


class OptimalStartModel(Surrogate):
    """When the fans start before occupancy (module docstring).

    Attributes
    ----------
    rate_k_per_h_ : float
        The recovery rate ``r`` [K/h]; ``inf`` when the record shows no optimal start.
    band_k_ : float
        The band ``b`` [K] the room may lie above the setpoint without an early start.
    max_lead_h_ : float
        The longest lead the record shows [h] (0: no optimal start).
    after_break_lead_h_ : float
        The median lead of the record's mornings after a day without operation [h] (0 when it has fewer than
        two).
    fit_info_ : dict
        Mornings seen and used, RMSE of the lead [h], or why there is no optimal start.
    """

    _params = ()
    _fitted = ("rate_k_per_h_", "band_k_", "max_lead_h_", "after_break_lead_h_", "fit_info_")

    def fit(self, frame: pd.DataFrame) -> OptimalStartModel:
        """Calibrate on a BAS frame (without ``occupied_on``: no optimal start).

        Raises
        ------
        ValueError
            Missing columns other than ``occupied_on``.
        """
        self.rate_k_per_h_, self.band_k_, self.max_lead_h_, self.after_break_lead_h_ = float("inf"), 0.0, 0.0, 0.0
        if "occupied_on" not in frame.columns:
            self.fit_info_ = {"mornings": 0, "used": 0, "note": "no occupied_on column: fans start at occupancy"}
            return self
        leads = morning_leads(frame)
        if leads.empty:
            self.fit_info_ = {"mornings": 0, "used": 0, "note": "no occupied day in the record"}
            return self
        lead = leads["lead_h"].to_numpy(float)
        dt = (leads["t_room_c"] - leads["t_set_c"]).to_numpy(float)
        longest = float(np.nanmax(lead))
        brk = leads["after_break"].to_numpy(bool)
        use = np.isfinite(dt) & (lead > 0.0) & (lead < longest - 1e-9) & ~brk
        info = {"mornings": int(len(leads)), "used": int(use.sum()), "longest_lead_h": longest,
                "mean_lead_h": float(np.nanmean(lead))}
        if use.sum() < MIN_DAYS:
            self.fit_info_ = {**info, "note": f"fewer than {MIN_DAYS} mornings with a lead between 0 and the "
                              "longest: fans start at occupancy"}
            return self
        x = np.column_stack([dt[use], np.ones(int(use.sum()))])
        (alpha, beta), *_ = np.linalg.lstsq(x, lead[use], rcond=None)
        if not alpha > 0.0:
            self.fit_info_ = {**info, "note": f"the lead does not grow with the room temperature (slope {alpha:.3g} "
                              "h/K): fans start at occupancy"}
            return self
        self.rate_k_per_h_ = float(1.0 / alpha)
        self.band_k_ = float(-beta / alpha)
        self.max_lead_h_ = longest
        self.after_break_lead_h_ = float(np.median(lead[brk])) if brk.sum() >= 2 else 0.0
        res = x @ np.array([alpha, beta]) - lead[use]
        self.fit_info_ = {**info, "rmse_h": float(np.sqrt(np.mean(res ** 2))), "rate_k_per_h": self.rate_k_per_h_,
                          "band_k": self.band_k_, "after_break_mornings": int(brk.sum()),
                          "after_break_lead_h": self.after_break_lead_h_}
        return self

    @property
    def active(self) -> bool:
        """Whether the record shows an optimal start."""
        self._check_fitted()
        return bool(np.isfinite(self.rate_k_per_h_) and self.max_lead_h_ > 0.0)

    def lead_h(self, t_room_c, t_set_c):
        """The lead [h] the rule asks for at room temperature ``t_room_c`` and setpoint ``t_set_c`` [°C] (arrays
        broadcast), between 0 and the longest lead."""
        self._check_fitted()
        if not self.active:
            return np.zeros(np.broadcast(np.asarray(t_room_c), np.asarray(t_set_c)).shape)
        lead = (np.asarray(t_room_c, float) - np.asarray(t_set_c, float) - self.band_k_) / self.rate_k_per_h_
        return np.clip(lead, 0.0, self.max_lead_h_)

    def schedule(self, frame: pd.DataFrame, zone_load, t_room0: float | None = None, *,
                 after_break: bool = False) -> pd.DataFrame:
        """The forecast day ``frame`` with the fans' predicted start: ``occupied_on`` = its ``fan_on`` (the
        schedule) and ``fan_on`` from the first step at which the rule of the module docstring holds, with the
        room of ``zone_load.predict`` run with the fans off before occupancy (``after_break``: at least
        :attr:`after_break_lead_h_` early). A frame that has ``occupied_on`` already is returned as it is.
        """
        self._check_fitted()
        if "occupied_on" in frame.columns:
            return frame
        if "fan_on" not in frame.columns:
            raise InputError("OptimalStartModel.schedule: the frame needs a fan_on column (the occupancy schedule)")
        out = frame.copy()
        occ = out["fan_on"].to_numpy(float) > 0.5
        out["occupied_on"] = occ.astype(np.int8)
        if not self.active or not occ.any():
            return out
        room = zone_load.predict(out, t_room0=t_room0)["t_room_c"].to_numpy(float)
        idx = out.index
        fan = occ.copy()
        t_set = out["t_set_c"].to_numpy(float)
        starts = np.flatnonzero(occ & ~np.concatenate([[False], occ[:-1]]))
        for s in starts:
            t_occ = idx[s]
            first = s
            for i in range(s - 1, -1, -1):
                left_h = (t_occ - idx[i]).total_seconds() / 3600.0
                if left_h > self.max_lead_h_ + 1e-9 or occ[i]:
                    break
                if float(self.lead_h(room[i], t_set[s])) >= left_h:
                    first = i  # the rule already asks to run: the start is at least this early
            if after_break and self.after_break_lead_h_ > 0.0 and s > 0:
                step_h = (idx[s] - idx[s - 1]).total_seconds() / 3600.0
                first = min(first, max(0, s - int(round(self.after_break_lead_h_ / step_h))))
            fan[first:s] = True
        out["fan_on"] = fan.astype(out["fan_on"].dtype)
        return out

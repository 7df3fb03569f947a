"""The emulator's time loop: floors, AHUs, secondary loop, heat exchanger, tank, heat pump.

One step of ``BuildingConfig.step_s`` (1 min by default):

1. sensors: return air (room air plus plenum rise) with noise for the controller;
2. AHU: outdoor-air mixing; coil inlet water from the plate heat exchanger;
   coil (dry/wet) at the valve's installed flow; supply air = coil leaving air
   plus supply-fan heat;
3. floors: exact discrete update of the thermal network and the moisture state;
4. PI loop on return air -> valve (with actuator dead band), applied next step;
5. secondary loop: coil returns mix; the heat exchanger, primary flow equal to the
   secondary flow, cools it against the tank's bottom water and returns the warmed
   primary stream to the tank's top;
6. heat pump: in the off-peak window, draws the top water, cools it to the day's
   charge setpoint and returns it at the bottom, until the top is within a band of
   the setpoint;
7. tank: plug flow, conduction, standby gain, buoyancy mixing.

The emulator knows nothing of the surrogates; the hidden truths it writes (coil
duty, demand, limit temperature) come from its own models.
"""
from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import date

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import TeschargeError
from .bas import bas_frame
from .coil import CP_W, rated_coil, valve_flow_fraction
from .config import AIR_DENSITY_KG_M3, CONVENTIONAL_CHARGE_C, WATER_DENSITY_KG_M3, BuildingConfig
from .plant import heat_exchanger_effectiveness, heat_pump_cop, wet_bulb_c
from .schedule import ahu_on, gain_fractions, hour_of_day, in_window, working_days
from .tank import CP_WATER_J_KGK, StratifiedTank
from .zone import CP_AIR_J_KGK, build_network, latent_kgs, solair_temperature_c, transmitted_solar_w

log = logging.getLogger("tescharge.emulator")

WEATHER_COLUMNS = ("t_oa_c", "rh_oa_pct", "p_oa_pa", "ghi_wm2", "poa_n_wm2", "poa_e_wm2",
                   "poa_s_wm2", "poa_w_wm2")


class EmulatorError(TeschargeError, ValueError):
    """Bad input to the emulator; the message names what is wrong."""


@dataclass
class EmulationResult:
    """What one emulation produced."""

    bas: pd.DataFrame
    """5-min frame: BAS points, weather, and hidden ``true_`` columns."""
    daily: pd.DataFrame
    """One row per simulated day: charge, discharge, heat pump, stratification."""
    trace: pd.DataFrame | None
    """Internal 1-min states and flows (when asked for): for balances and debugging."""
    config: BuildingConfig
    seed: int
    meta: dict = field(default_factory=dict)

    def to_parquet(self, path) -> None:
        """Write the 5-min frame (Parquet, the run's settings in ``attrs``) and,
        beside it, ``<stem>.daily.csv``."""
        from pathlib import Path

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        frame = self.bas.copy()
        frame.attrs = {k: (v if isinstance(v, (int, float, str)) else str(v)) for k, v in self.meta.items()}
        frame.to_parquet(path)
        self.daily.to_csv(path.with_name(path.stem + ".daily.csv"))


def _charge_schedule(charge_setpoint_c, days: list[date], spinup_days: int,
                     cfg: BuildingConfig) -> dict[date, float]:
    """Per simulated day, the setpoint of the charge in the night leading into it [C].

    A per-day table must cover the reported days; spin-up days it does not name take
    the first reported day's value.
    """
    lo, hi = cfg.tank.min_charge_c, cfg.tank.max_charge_c
    if isinstance(charge_setpoint_c, (Mapping, pd.Series)):
        items = {pd.Timestamp(k).date(): float(v) for k, v in dict(charge_setpoint_c).items()}
        first = days[spinup_days]
        for d in days[:spinup_days]:
            if d not in items and first in items:
                items[d] = items[first]
        missing = [d for d in days if d not in items]
        if missing:
            raise EmulatorError(
                f"charge setpoint schedule has no value for {len(missing)} simulated day(s), "
                f"first {missing[0].isoformat()}"
            )
        schedule = {d: items[d] for d in days}
    else:
        schedule = {d: float(charge_setpoint_c) for d in days}
    for d, v in schedule.items():
        if not (lo <= v <= hi) or not math.isfinite(v):
            raise EmulatorError(
                f"charge setpoint {v!r} C for {d.isoformat()} is outside the tank's "
                f"{lo:g}-{hi:g} C charging range"
            )
    return schedule


def read_charge_table(path) -> dict[date, float]:
    """A per-night charge table from a CSV file with the columns ``date,charge_setpoint_c``.

    Each row gives the setpoint [C] of the charge in the night leading into ``date``
    (YYYY-MM-DD), e.g. the nights of a commissioning test with varied charges.

    Raises
    ------
    EmulatorError
        Naming the file and, where it applies, the row (1 = the header) and the value: a file
        that cannot be read or is not text, no header or a header without the two columns, no
        rows, a date that does not parse, a setpoint that is not a number, a date given twice.
    """
    import csv
    import io
    from pathlib import Path

    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise EmulatorError(f"charge table {path}: cannot be read ({exc.strerror or exc})") from exc
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise EmulatorError(f"charge table {path}: not a text file (byte {exc.start} is not UTF-8)") from exc
    if "\x00" in text:
        raise EmulatorError(f"charge table {path}: not a text file (it holds NUL bytes)")
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or not any(c.strip() for c in rows[0]):
        raise EmulatorError(f"charge table {path}: empty; expected a header 'date,charge_setpoint_c'")
    header = [c.strip() for c in rows[0]]
    if "date" not in header or "charge_setpoint_c" not in header:
        raise EmulatorError(f"charge table {path}: row 1 must be the header 'date,charge_setpoint_c', "
                            f"got {','.join(rows[0])!r}")
    i_d, i_v = header.index("date"), header.index("charge_setpoint_c")
    table: dict[date, float] = {}
    for r, raw_fields in enumerate(rows[1:], start=2):
        fields = [c.strip() for c in raw_fields]
        if not any(fields):
            continue
        if len(fields) != len(header):
            raise EmulatorError(f"charge table {path}: row {r} has {len(fields)} field(s), the header "
                                f"{len(header)}: {','.join(raw_fields)!r}")
        try:
            d = date.fromisoformat(fields[i_d])
        except ValueError as exc:
            raise EmulatorError(f"charge table {path}: row {r}, column date: {fields[i_d]!r} is not a "
                                "date (YYYY-MM-DD)") from exc
        try:
            v = float(fields[i_v])
        except ValueError as exc:
            raise EmulatorError(f"charge table {path}: row {r}, column charge_setpoint_c: {fields[i_v]!r} "
                                "is not a number") from exc
        if d in table:
            raise EmulatorError(f"charge table {path}: row {r}: date {d.isoformat()} is given twice")
        table[d] = v
    if not table:
        raise EmulatorError(f"charge table {path}: a header but no rows")
    return table


def _zone_setpoint(zone_setpoint_c, index: pd.DatetimeIndex) -> np.ndarray:
    """The zone setpoint on the grid [C]: a constant, or a Series forward-filled."""
    if isinstance(zone_setpoint_c, pd.Series):
        s = zone_setpoint_c.sort_index().reindex(index, method="ffill")
        if s.isna().any():
            first = s.index[s.isna()][0]
            raise EmulatorError(f"zone setpoint schedule does not cover {first} (starts {zone_setpoint_c.index.min()})")
        values = s.to_numpy(float)
    else:
        values = np.full(len(index), float(zone_setpoint_c))
    bad = ~((values >= 18.0) & (values <= 32.0))
    if bad.any():
        i = int(np.argmax(bad))
        raise EmulatorError(f"zone setpoint {values[i]:g} C at {index[i]} is outside 18-32 C")
    return values


def _check_weather(weather: pd.DataFrame, step_s: float) -> None:
    missing = [c for c in WEATHER_COLUMNS if c not in weather.columns]
    if missing:
        raise EmulatorError(f"weather frame lacks column(s) {', '.join(missing)}")
    idx = weather.index
    if not isinstance(idx, pd.DatetimeIndex) or idx.tz is None:
        raise EmulatorError("weather index must be a tz-aware DatetimeIndex")
    if len(idx) < 2:
        raise EmulatorError("weather frame has fewer than two rows")
    steps = np.asarray((idx[1:] - idx[:-1]).total_seconds(), float)
    bad = np.flatnonzero(steps != step_s)
    if bad.size:
        i = int(bad[0])
        raise EmulatorError(
            f"weather index is not a regular {step_s:g}-s grid: gap of {steps[i]:g} s after {idx[i]} "
            f"({bad.size} irregular step(s)); resample it (load_weather(step_min=...)) first"
        )
    for c in WEATHER_COLUMNS:
        v = weather[c].to_numpy(float)
        nan = np.flatnonzero(~np.isfinite(v))
        if nan.size:
            raise EmulatorError(
                f"weather column {c} has {nan.size} missing value(s), first at {idx[nan[0]]}"
            )


@dataclass
class PlantState:
    """Everything the building carries from one step to the next: save it after any day,
    restore it, and the run goes on as if it had never stopped.

    A state belongs to the :class:`Building` that made it (its weather grid, configuration and
    seed). :meth:`to_bytes` and :meth:`from_bytes` serialise it without pickle.
    """

    step: int
    """Index of the next step on the building's grid [-]."""
    x_c: np.ndarray
    """Each floor's thermal network: room air, internal mass, wall (n_floors, 3) [C]."""
    w_room: np.ndarray
    """Each floor's room humidity ratio [kg/kg]."""
    tank_c: np.ndarray
    """Tank layer temperatures, top to bottom [C]."""
    valve: np.ndarray
    """Each coil valve's position, applied at the next step [fraction]."""
    integ_ks: np.ndarray
    """Each PI loop's integral of the return-air error [K s]."""
    t_chws_c: float
    """Chilled-water supply leaving the plate heat exchanger [C]."""
    t_chwr_c: float
    """Return header (the mixed coil returns) [C]."""
    hp_latched: bool
    """The heat pump has filled the tank in this window and stays off."""
    ahu_started: bool
    """The AHUs were started early this morning (optimal start) and keep running."""
    rng_state: dict
    """State of the BAS sensor-noise generator (numpy ``bit_generator.state``)."""

    _ARRAYS = ("x_c", "w_room", "tank_c", "valve", "integ_ks")
    _SCALARS = ("step", "t_chws_c", "t_chwr_c", "hp_latched", "ahu_started")

    def to_bytes(self) -> bytes:
        """The state as bytes (``numpy.savez`` of its arrays and a JSON header)."""
        import io
        import json

        buf = io.BytesIO()
        header = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in
                  ((k, getattr(self, k)) for k in self._SCALARS)}
        header["rng_state"] = self.rng_state
        np.savez(buf, header=np.frombuffer(json.dumps(header).encode(), np.uint8),
                 **{k: np.asarray(getattr(self, k), float) for k in self._ARRAYS})
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> PlantState:
        """Inverse of :meth:`to_bytes`."""
        import io
        import json

        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            header = json.loads(z["header"].tobytes().decode())
            arrays = {k: z[k].copy() for k in cls._ARRAYS}
        return cls(step=int(header["step"]), t_chws_c=float(header["t_chws_c"]),
                   t_chwr_c=float(header["t_chwr_c"]), hp_latched=bool(header["hp_latched"]),
                   ahu_started=bool(header["ahu_started"]), rng_state=header["rng_state"], **arrays)


class Building:
    """The virtual building as a steppable plant over one weather period.

    Built once from the weather, the configuration and the seed: the exogenous inputs (solar,
    internal gains with their day-to-day occupancy, the controller's sensor noise) are fixed by
    the seed for the whole period, so every strategy played on the same building meets the same
    disturbances (common random numbers). The state (:class:`PlantState`) is what changes.

    The plant advances by **charge days**. Day D's run starts when the charging window into D
    opens (``window_start_hour``, 22:00 on D-1) and ends when the next one opens: it holds the
    night's charge to D's setpoint and D's operation. The first run starts with the grid (00:00
    of the first day); after the last day comes a run of the last evening alone, labelled with
    the following day. This is BOPTEST's ``advance`` or a Gymnasium ``step`` with the charge
    setpoint as the action::

        b = Building(weather)
        state = b.initial_state(6.0)
        while not b.done(state):
            day_result, state = b.run_day(state, 6.0)

    Parameters
    ----------
    weather : DataFrame
        From :func:`tescharge.weather.load_weather` at the emulator's step (1 min by default),
        tz-aware index.
    config : BuildingConfig, optional
    zone_setpoint_c : float or Series, optional
        Zone setpoint [C] on the whole grid (a Series is forward-filled); default
        ``config.control.setpoint_c``. :meth:`run_day` can override it for a day.
    seed : int
        Seeds occupancy, the controller's sensor noise and the BAS sensor noise.
    """

    def __init__(self, weather: pd.DataFrame, *, config: BuildingConfig | None = None,
                 zone_setpoint_c=None, seed: int = 0):
        cfg = self.config = config or BuildingConfig()
        self.seed = int(seed)
        dt = self.dt = float(cfg.step_s)
        _check_weather(weather, dt)
        self.weather = weather
        idx = self.index = weather.index
        n = len(idx)
        self.t_set = _zone_setpoint(cfg.control.setpoint_c if zone_setpoint_c is None else zone_setpoint_c, idx)
        rng = np.random.default_rng(seed)
        floors = self.floors = cfg.floors
        nf = len(floors)
        nets = [build_network(f) for f in floors]
        m_air = self.m_air = np.array([f.supply_air_kgs for f in floors])
        self.coil = rated_coil(cfg.coil, float(m_air[cfg.reference_index]))
        self.x_oa = np.array([f.outdoor_air_fraction for f in floors])
        self.rise_ra = np.array([f.return_air_rise_k for f in floors])
        self.rise_fan = np.array([f.supply_fan_rise_k for f in floors])

        # --- exogenous inputs on the whole grid ---------------------------------------------
        t_oa = self.t_oa = weather["t_oa_c"].to_numpy(float)
        rh_oa = weather["rh_oa_pct"].to_numpy(float)
        p_oa = self.p_oa = weather["p_oa_pa"].to_numpy(float)
        self.w_oa = psy.humidity_ratio(t_oa, rh_oa, p_oa)
        ghi = weather["ghi_wm2"].to_numpy(float)
        poa = weather[["poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2"]].to_numpy(float)
        working = self.working = working_days(idx)
        ctl = cfg.control
        self.occupied = ahu_on(idx, working, ctl.start_hour, ctl.stop_hour)
        hour = hour_of_day(idx)
        lead = ctl.optimal_start_max_lead_h if ctl.optimal_start else 0.0
        self.precool = working & (hour >= ctl.start_hour - lead) & (hour < ctl.start_hour)
        self.hours_to_start = ctl.start_hour - hour
        day_codes = pd.factorize(pd.Index(idx.date))[0]
        n_days = day_codes.max() + 1
        day_factor = np.clip(rng.normal(1.0, 0.08, size=(n_days, nf)), 0.75, 1.25)
        solair = np.empty((n, nf))
        q_air = {True: np.empty((n, nf)), False: np.empty((n, nf))}
        q_mass = np.empty((n, nf))
        g_lat = np.empty((n, nf))
        for j, (f, net) in enumerate(zip(floors, nets)):
            occ, light, equip = gain_fractions(idx, working, day_factor[day_codes, j])
            area = f.floor_area_m2 * f.gain_scale
            people = occ * f.people_m2 * area
            sens = people * f.people_sensible_w + light * f.lighting_w_m2 * area + equip * f.equipment_w_m2 * area
            # Lights in the ceiling: part of their heat leaves with the return air when the fan runs.
            plenum = np.minimum(self.rise_ra[j] * f.return_air_m3h * AIR_DENSITY_KG_M3 / 3600.0 * CP_AIR_J_KGK,
                                light * f.lighting_w_m2 * area)
            sol = transmitted_solar_w(f, net, poa)
            rad = f.radiant_fraction
            q_air[True][:, j] = (1 - rad) * (sens + sol) - plenum
            q_air[False][:, j] = (1 - rad) * (sens + sol)
            q_mass[:, j] = rad * (sens + sol)
            solair[:, j] = solair_temperature_c(f, net, t_oa, poa, ghi)
            g_lat[:, j] = latent_kgs(people * f.people_latent_w)
        self.solair, self.q_air, self.q_mass, self.g_lat = solair, q_air, q_mass, g_lat

        # Discrete networks per fan state; the exogenous part of the input (all but the supply
        # air) for the whole grid at once, for both fan states (optimal start decides online).
        disc = {on: [net.discrete(on, dt) for net in nets] for on in (True, False)}
        self.ad = {on: np.array([a for a, _ in disc[on]]) for on in disc}
        self.bd_sa = {on: np.array([b[:, 4] for _, b in disc[on]]) for on in disc}
        self.exo = {}
        for on in (True, False):
            u_exo = np.stack([np.repeat(t_oa[:, None], nf, axis=1), solair, q_air[on], q_mass], axis=2)
            b_exo = np.array([b[:, :4] for _, b in disc[on]])  # (nf, 3, 4)
            self.exo[on] = np.einsum("fij,kfj->kfi", b_exo, u_exo)
        self.k_sup = np.array([net.k_supply_w_k for net in nets])
        self.k_amb_on = np.array([net.k_window_w_k + net.k_inf_on_w_k for net in nets])
        self.k_am = np.array([net.k_mass_w_k for net in nets])
        self.k_aw = np.array([net.k_wall_in_w_k for net in nets])
        m_inf_on = np.array([net.m_inf_on_kgs for net in nets])
        m_inf_off = np.array([net.m_inf_off_kgs for net in nets])
        self.m_inf = {True: m_inf_on, False: m_inf_off}
        m_moist = np.array([net.moisture_capacity_kg for net in nets])
        self.m_tot = {True: m_air + m_inf_on, False: m_inf_off}
        self.moist_decay = {on: np.exp(-self.m_tot[on] * dt / m_moist) for on in (True, False)}
        self.noise_ctrl = rng.normal(0.0, ctl.sensor_noise_k, size=(n, nf))
        self._rng_state0 = rng.bit_generator.state
        hp = cfg.heat_pump
        self.window = in_window(idx, hp.window_start_hour, hp.window_end_hour)
        self.t_wb = wet_bulb_c(t_oa, rh_oa, p_oa)
        # Charge days: a step belongs to the charge whose window it lies in or precedes.
        dates = np.asarray(idx.tz_localize(None).normalize(), "datetime64[D]")
        if hp.window_start_hour > hp.window_end_hour:
            label = dates + (hour >= hp.window_start_hour).astype("timedelta64[D]")
        else:
            label = dates - (hour < hp.window_start_hour).astype("timedelta64[D]")
        self.charge_day = label
        self.boundaries = np.concatenate([[0], np.flatnonzero(label[1:] != label[:-1]) + 1, [n]])

    # -------------------------------------------------------------------------------------
    def initial_state(self, charge_setpoint_c: float) -> PlantState:
        """The state at the first step: the tank mixed at ``charge_setpoint_c`` [C], the floors 2 K
        above the first day's mean outdoor air, valves closed."""
        nf = len(self.floors)
        t0_air = float(np.mean(self.t_oa[: min(len(self.t_oa), 1440)])) + 2.0
        tank = StratifiedTank.uniform(self.config.tank, float(charge_setpoint_c))
        return PlantState(step=0, x_c=np.full((nf, 3), t0_air), w_room=np.full(nf, float(self.w_oa[0])),
                          tank_c=tank.t_c.copy(), valve=np.zeros(nf), integ_ks=np.zeros(nf),
                          t_chws_c=float(tank.t_c[-1]), t_chwr_c=float(tank.t_c[-1]), hp_latched=False,
                          ahu_started=False, rng_state=dict(self._rng_state0))

    def done(self, state: PlantState) -> bool:
        """Whether the state is at the end of the grid."""
        return state.step >= len(self.index)

    def day_of(self, state: PlantState) -> date:
        """The charge day that :meth:`run_day` would run from ``state``."""
        if self.done(state):
            raise EmulatorError("the state is at the end of the weather period; no day is left to run")
        return pd.Timestamp(self.charge_day[state.step]).date()

    def days(self) -> list[date]:
        """The charge days of the grid, in order (see the class docstring)."""
        return [pd.Timestamp(self.charge_day[b]).date() for b in self.boundaries[:-1]]

    def run_day(self, state: PlantState, charge_setpoint_c: float, *, zone_setpoint_c=None,
                keep_trace: bool = True) -> tuple[EmulationResult, PlantState]:
        """Run one charge day from ``state``: the night's charge to ``charge_setpoint_c`` and the
        day's operation (see the class docstring).

        Parameters
        ----------
        state : PlantState
            At the start of a charge day (:meth:`initial_state`, or what a previous
            :meth:`run_day` returned); it is not modified.
        charge_setpoint_c : float
            The heat pump's setpoint for this night's charge [C], within the tank's charging range.
        zone_setpoint_c : float or Series, optional
            The zone setpoint for this day [C] (a Series is forward-filled onto the day's grid and
            must cover it); default the building's.
        keep_trace : bool
            Keep the 1-min trace in the result (default; the judging counts minutes from it).

        Returns
        -------
        (EmulationResult, PlantState)
            The day's BAS frame, per-calendar-day summary and trace (``meta["day"]``,
            ``meta["segment_start"]``, ``meta["segment_end"]``), and the state after it.
        """
        i0 = int(state.step)
        pos = np.searchsorted(self.boundaries, i0)
        if self.done(state) or pos >= len(self.boundaries) or self.boundaries[pos] != i0:
            raise EmulatorError(f"run_day: state step {i0} is not the start of a charge day of this building")
        i1 = int(self.boundaries[pos + 1])
        cfg = self.config
        sp = float(charge_setpoint_c)
        lo, hi = cfg.tank.min_charge_c, cfg.tank.max_charge_c
        day = self.day_of(state)
        if not (math.isfinite(sp) and lo <= sp <= hi):
            raise EmulatorError(f"charge setpoint {charge_setpoint_c!r} C for {day.isoformat()} is outside the "
                                f"tank's {lo:g}-{hi:g} C charging range")
        seg = slice(i0, i1)
        idx = self.index[seg]
        if zone_setpoint_c is None:
            t_set = self.t_set[seg]
        else:
            t_set = _zone_setpoint(zone_setpoint_c, idx)
        trace, new = self._simulate(state, i0, i1, sp, t_set)
        truths = _truths(trace, self.floors, self.coil, self.m_air, self.x_oa, self.rise_fan, self.w_oa[seg],
                         self.t_oa[seg], t_set, self.p_oa[seg], trace["fan_on"].to_numpy())
        rng = np.random.default_rng()
        rng.bit_generator.state = state.rng_state
        bas = bas_frame(trace, self.weather.iloc[seg], truths, cfg, rng, cfg.reference_index)
        new.rng_state = rng.bit_generator.state
        meta = {"seed": self.seed, "step_s": self.dt, "day": day.isoformat(), "charge_setpoint_c": sp,
                "segment_start": str(idx[0]), "segment_end": str(idx[-1]),
                "weather_source": str(self.weather.attrs.get("source", "frame")),
                "reference_floor": cfg.reference_floor}
        result = EmulationResult(bas=bas, daily=daily_summary(trace, cfg), trace=trace if keep_trace else None,
                                 config=cfg, seed=self.seed, meta=meta)
        return result, new

    # -------------------------------------------------------------------------------------
    def _simulate(self, state: PlantState, i0: int, i1: int, sp: float, t_set: np.ndarray):
        """The time loop over steps ``i0 .. i1-1`` at one charge setpoint; the trace and the new state."""
        cfg = self.config
        dt = self.dt
        n = i1 - i0
        nf = len(self.floors)
        coil = self.coil
        m_air, x_oa, rise_ra, rise_fan = self.m_air, self.x_oa, self.rise_ra, self.rise_fan
        t_oa, w_oa, p_oa = self.t_oa, self.w_oa, self.p_oa
        x = state.x_c.copy()
        w_room = state.w_room.copy()
        tank = StratifiedTank(cfg.tank, state.tank_c.copy())
        valve, integ = state.valve.copy(), state.integ_ks.copy()
        t_chws, t_chwr = float(state.t_chws_c), float(state.t_chwr_c)
        hp_latched, started = bool(state.hp_latched), bool(state.ahu_started)
        m_loop = cfg.heat_exchanger.loop_volume_m3 * WATER_DENSITY_KG_M3
        ctl, hpc = cfg.control, cfg.heat_pump
        cop = heat_pump_cop(np.full(n, sp), self.t_wb[i0:i1], hpc)
        kp, ti = ctl.kp_per_k, ctl.ti_s
        rate, band = ctl.optimal_start_rate_k_per_h, ctl.optimal_start_band_k
        hyst = cfg.coil.valve_hysteresis_pct / 100.0
        rangeability, authority = cfg.coil.valve_rangeability, cfg.coil.valve_authority
        m_w_design = coil.m_water_design_kgs
        ambient_tank = cfg.tank.ambient_c

        rec = {name: np.empty((n, nf)) for name in (
            "w_room", "t_ra_c", "t_ma_c", "w_ma", "t_coil_out_c",
            "w_sa", "t_sa_c", "valve", "m_w_kgs", "q_coil_kw", "t_wo_c")}
        states = np.empty((n, nf, 3))
        rec1 = {name: np.empty(n) for name in (
            "t_chws_c", "t_chwr_c", "m_sec_kgs", "t_tes_out_c", "t_tes_ret_c", "q_tes_kw", "m_hp_kgs",
            "q_hp_kw", "p_hp_kw", "t_hp_sup_c", "e_adv_j", "e_loss_j")}
        layers = np.empty((n, cfg.tank.n_nodes))
        fan = np.zeros(n, bool)
        zeros = np.zeros(nf)
        for i in range(n):
            k = i0 + i
            # 0. AHU run signal: the occupancy schedule, or an optimal start before it
            if self.occupied[k]:
                on = True
            elif self.precool[k]:
                if not started:
                    warmest = float(np.max(x[:, 0] + self.noise_ctrl[k]))
                    started = (warmest - t_set[i] - band) / rate >= self.hours_to_start[k]
                on = started
            else:
                on = started = False
            fan[i] = on
            # 1. return air and mixing
            t_ra = x[:, 0] + (rise_ra if on else 0.0)
            # 2. heat exchanger: the return header against the tank's bottom water
            t_out = float(tank.t_c[-1])
            m_w = m_w_design * valve_flow_fraction(valve, rangeability, authority) if on else zeros
            m_sec = float(m_w.sum())
            if m_sec > 1e-6:
                eps = float(heat_exchanger_effectiveness(m_sec, cfg.heat_exchanger))
                t_chws = t_chwr - eps * (t_chwr - t_out)
                t_ret = t_out + eps * (t_chwr - t_out)
            else:
                t_ret = t_out
            # 3. AHU and coil
            if on:
                t_ma = x_oa * t_oa[k] + (1.0 - x_oa) * t_ra
                w_ma = x_oa * w_oa[k] + (1.0 - x_oa) * w_room
                c = coil._evaluate(t_ma, w_ma, np.full(nf, t_chws), m_air, m_w, p_oa[k], 2)
                t_co, w_sa, q_coil, t_wo = c.t_air_out_c, c.w_air_out, c.q_kw, c.t_water_out_c
                t_sa = t_co + rise_fan
                m_sup = m_air
            else:
                t_ma = t_ra
                w_ma = w_room
                t_co = t_sa = t_ra
                w_sa = w_room
                q_coil = zeros
                t_wo = np.full(nf, t_chws)
                m_sup = zeros
            states[i] = x
            for name, v in (("w_room", w_room), ("t_ra_c", t_ra), ("t_ma_c", t_ma), ("w_ma", w_ma),
                            ("t_coil_out_c", t_co), ("w_sa", w_sa), ("t_sa_c", t_sa), ("valve", valve),
                            ("m_w_kgs", m_w), ("q_coil_kw", q_coil), ("t_wo_c", t_wo)):
                rec[name][i] = v
            # 4. floors: heat network and moisture
            x = (self.ad[on] * x[:, None, :]).sum(axis=2) + self.exo[on][k] + self.bd_sa[on] * t_sa[:, None]
            w_eq = (m_sup * w_sa + self.m_inf[on] * w_oa[k] + self.g_lat[k, :]) / self.m_tot[on]
            w_room = w_eq + (w_room - w_eq) * self.moist_decay[on]
            # 4b. PI on measured return air -> valve for the next step
            if on:
                err = t_ra + self.noise_ctrl[k] - t_set[i]
                u_pi = kp * (err + integ / ti)
                sat_hi = (u_pi >= 1.0) & (err > 0)
                sat_lo = (u_pi <= 0.0) & (err < 0)
                integ = np.where(sat_hi | sat_lo, integ, integ + err * dt)
                cmd = np.clip(kp * (err + integ / ti), 0.0, 1.0)
                move = np.abs(cmd - valve) > hyst / 2
                valve = np.where(move, cmd - np.sign(cmd - valve) * hyst / 2, valve)
                valve = np.clip(valve, 0.0, 1.0)
            else:
                integ = zeros
                valve = zeros
            # 5. return header, fed by the coil returns (explicit, conservative)
            rec1["t_chws_c"][i] = t_chws
            rec1["t_chwr_c"][i] = t_chwr
            if m_sec > 1e-6:
                t_chwr += dt / m_loop * float((m_w * (t_wo - t_chwr)).sum())
            # 6. heat pump: charges in the window until the top is within a band of the setpoint;
            #    while the AHUs pre-cool in the window it follows their load again.
            in_win = bool(self.window[k])
            if not in_win or (on and not self.occupied[k]):
                hp_latched = False
            t_top = float(tank.t_c[0])
            m_hp = q_hp = p_hp = 0.0
            if in_win and not hp_latched:
                if t_top - sp <= hpc.full_band_k:
                    hp_latched = True
                else:
                    m_hp = min(hpc.capacity_kw / (CP_W * (t_top - sp)), hpc.max_flow_kgs)
                    q_hp = m_hp * CP_W * (t_top - sp)
                    p_hp = q_hp / cop[i]
            # 7. tank (its layers recorded at the start of the step, as every state)
            layers[i] = tank.t_c
            _, _, e_adv, e_loss = tank.step(dt, m_sec, t_ret, m_hp, sp, ambient_tank)
            rec1["m_sec_kgs"][i] = m_sec
            rec1["t_tes_out_c"][i] = t_out
            rec1["t_tes_ret_c"][i] = t_ret
            rec1["q_tes_kw"][i] = m_sec * CP_W * (t_ret - t_out)
            rec1["m_hp_kgs"][i] = m_hp
            rec1["q_hp_kw"][i] = q_hp
            rec1["p_hp_kw"][i] = p_hp
            rec1["t_hp_sup_c"][i] = sp if q_hp > 0 else np.nan
            rec1["e_adv_j"][i] = e_adv
            rec1["e_loss_j"][i] = e_loss

        rec["t_room_c"], rec["t_mass_c"], rec["t_wall_c"] = states[:, :, 0], states[:, :, 1], states[:, :, 2]
        # Steady holding condition: the supply air that keeps the return air at setpoint
        # against the floor's current gains (the basis of the hidden demand).
        t_a_star = t_set[:, None] - rise_ra
        gain = (self.k_amb_on * (t_oa[i0:i1, None] - t_a_star) + self.k_am * (states[:, :, 1] - t_a_star)
                + self.k_aw * (states[:, :, 2] - t_a_star) + self.q_air[True][i0:i1])
        rec["t_sa_need_c"] = t_a_star - gain / self.k_sup
        for name, arr in (("t_solair_c", self.solair), ("q_int_mass_w", self.q_mass), ("g_latent_kgs", self.g_lat)):
            rec[name] = arr[i0:i1]
        rec["q_int_air_w"] = np.where(fan[:, None], self.q_air[True][i0:i1], self.q_air[False][i0:i1])
        rec1["e_tank_j"] = tank.layer_mass_kg * CP_WATER_J_KGK * layers.sum(axis=1)
        rec1["t_tes_avg_c"] = layers.mean(axis=1)
        sensors = tank.sensor_temperatures(layers)
        trace = _trace_frame(self.index[i0:i1], self.floors, rec, rec1, sensors, fan, self.occupied[i0:i1], t_set,
                             t_oa[i0:i1], w_oa[i0:i1], self.working[i0:i1])
        trace.attrs["final_tank_energy_j"] = tank.energy_j()
        new = PlantState(step=i1, x_c=x, w_room=w_room, tank_c=tank.t_c.copy(), valve=valve.copy(),
                         integ_ks=integ.copy(), t_chws_c=t_chws, t_chwr_c=t_chwr, hp_latched=hp_latched,
                         ahu_started=started, rng_state=state.rng_state)
        return trace, new


def emulate(
    weather: pd.DataFrame,
    charge_setpoint_c=CONVENTIONAL_CHARGE_C,
    *,
    config: BuildingConfig | None = None,
    zone_setpoint_c=None,
    seed: int = 0,
    spinup_days: int = 0,
    keep_trace: bool = False,
    progress: bool = False,
) -> EmulationResult:
    """Run the virtual building over the weather's period: :class:`Building` day after day.

    Parameters
    ----------
    weather : DataFrame
        From :func:`tescharge.weather.load_weather` at the emulator's step
        (1 min by default), tz-aware index.
    charge_setpoint_c : float or mapping date -> float
        Tank charge setpoint [C] for the night leading into each day; one value for
        conventional operation (default :data:`CONVENTIONAL_CHARGE_C`).
    zone_setpoint_c : float or Series, optional
        Zone setpoint [C]; a Series is forward-filled onto the grid.
        Default: ``config.control.setpoint_c``.
    seed : int
        Seeds sensor noise and day-to-day occupancy; same seed, same output.
    spinup_days : int
        Leading days simulated to settle the building's masses but not reported.
    keep_trace : bool
        Also return the internal 1-min states and flows.
    progress : bool
        Show a progress bar (one tick per simulated day).
    """
    building = Building(weather, config=config, zone_setpoint_c=zone_setpoint_c, seed=seed)
    cfg = building.config
    idx = building.index
    days = sorted(set(idx.date))
    if spinup_days >= len(days):
        raise EmulatorError(f"spinup_days={spinup_days} leaves no day to report out of {len(days)}")
    schedule = _charge_schedule(charge_setpoint_c, days, spinup_days, cfg)
    bar = None
    if progress:
        from ..progress import bar as progress_bar

        bar = progress_bar(len(building.boundaries) - 1, "emulating")
    state = building.initial_state(schedule[days[0]])
    traces, bases = [], []
    while not building.done(state):
        d = building.day_of(state)
        sp = schedule.get(d, schedule[days[0]] if d < days[0] else schedule[days[-1]])
        day, state = building.run_day(state, sp)
        traces.append(day.trace)
        bases.append(day.bas)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    trace = pd.concat(traces)
    trace.attrs["final_tank_energy_j"] = traces[-1].attrs["final_tank_energy_j"]
    first_reported = pd.Timestamp(days[spinup_days]).tz_localize(idx.tz)
    trace = trace.loc[trace.index >= first_reported]
    bas = pd.concat(bases)
    bas = bas.loc[bas.index >= first_reported]
    daily = daily_summary(trace, cfg)
    meta = {"seed": seed, "spinup_days": spinup_days, "step_s": building.dt,
            "weather_source": str(weather.attrs.get("source", "frame")),
            "reference_floor": cfg.reference_floor, "optimal_start": bool(cfg.control.optimal_start),
            "coil_ua_air_kw_k": building.coil.ua_air_kw_k,
            "coil_ua_water_design_kw_k": building.coil.ua_water_design_kw_k}
    return EmulationResult(bas=bas, daily=daily, trace=trace if keep_trace else None,
                           config=cfg, seed=seed, meta=meta)


def emulate_period(weather: str, start, end, charge_setpoint_c=CONVENTIONAL_CHARGE_C, *,
                   spinup_days: int = 7, seed: int = 0, config: BuildingConfig | None = None,
                   progress: bool = False) -> EmulationResult:
    """Load ``weather`` at the emulator's step and run the building over ``start`` .. ``end``
    (inclusive days), simulating ``spinup_days`` before ``start`` unreported.

    Parameters
    ----------
    weather : str or path
        A :func:`tescharge.weather.load_weather` source.
    start, end : date-like
        First and last reported day.

    The run's settings go into ``result.meta`` (and so into the Parquet file's attributes).
    """
    from ..weather import load_weather

    cfg = config or BuildingConfig()
    start, end = pd.Timestamp(start), pd.Timestamp(end)
    step_min = cfg.step_s / 60.0
    if step_min != int(step_min):
        raise EmulatorError(f"step_s={cfg.step_s:g} is not a whole number of minutes")
    w = load_weather(weather, step_min=int(step_min), start=start - pd.Timedelta(days=spinup_days), end=end)
    result = emulate(w, charge_setpoint_c, config=cfg, seed=seed, spinup_days=spinup_days, progress=progress)
    result.meta.update(weather=str(weather), start=str(start.date()), end=str(end.date()),
                       charge_setpoint_c=charge_setpoint_c if isinstance(charge_setpoint_c, (int, float))
                       else "per-day table")
    return result


def _trace_frame(idx, floors, rec, rec1, sensors, fan, occupied, t_set, t_oa, w_oa, working) -> pd.DataFrame:
    cols = {"fan_on": fan.astype(np.int8), "occupied": occupied.astype(np.int8), "working_day": working,
            "t_set_c": t_set,
            "t_oa_c": t_oa, "w_oa": w_oa}
    for name, arr in rec.items():
        for j, f in enumerate(floors):
            cols[f"{name}__{f.name}"] = arr[:, j]
    cols.update(rec1)
    for s in range(sensors.shape[1]):
        cols[f"t_tes_l{s + 1:02d}_c"] = sensors[:, s]
    return pd.DataFrame(cols, index=idx)


def _truths(trace, floors, coil, m_air, x_oa, rise_fan, w_oa, t_oa, t_set, p_oa, fan) -> pd.DataFrame:
    """Hidden truths per 1-min sample: each floor's demand and the reference limit temperature.

    Demand holds the return air at setpoint in steady state: the coil must cool
    mixed air (return at setpoint, the room's actual humidity) to the supply
    temperature that balances the floor's current gains, less fan heat. Its total
    (sensible + latent) duty is taken with the leaving humidity the coil itself
    gives at its limit (valve open, warmest water that meets the target).
    ``true_t_lim_c`` is that warmest water inlet; it equals the mixed-air
    temperature when no cooling is needed and 0 C when no inlet >= 0 C suffices.
    """
    n = len(trace)
    out = {}
    on = fan.astype(bool)
    for j, f in enumerate(floors):
        t_ret = t_set  # return air held at setpoint
        w_room = trace[f"w_room__{f.name}"].to_numpy()
        t_ma = x_oa[j] * t_oa + (1 - x_oa[j]) * t_ret
        w_ma = x_oa[j] * w_oa + (1 - x_oa[j]) * w_room
        target = trace[f"t_sa_need_c__{f.name}"].to_numpy() - rise_fan[j]
        t_lim = np.full(n, np.nan)
        demand = np.zeros(n)
        if on.any():
            sel = on
            ma = np.full(int(sel.sum()), m_air[j])
            tl = coil.limit_inlet_temperature_c(t_ma[sel], w_ma[sel], target[sel], ma)
            st = coil.evaluate(t_ma[sel], w_ma[sel], tl, ma, np.full_like(tl, coil.m_water_design_kgs),
                               p_oa[sel])
            t_leave = np.minimum(target[sel], t_ma[sel])
            h_in = psy.enthalpy_kj_per_kg(t_ma[sel], w_ma[sel])
            h_out = psy.enthalpy_kj_per_kg(t_leave, np.minimum(st.w_air_out, w_ma[sel]))
            demand[sel] = np.maximum(m_air[j] * (h_in - h_out), 0.0)
            t_lim[sel] = tl
        out[f"true_q_demand_{f.name}_kw"] = demand
        out[f"true_t_lim_{f.name}_c"] = t_lim
    return pd.DataFrame(out, index=trace.index)


def daily_summary(trace: pd.DataFrame, cfg: BuildingConfig) -> pd.DataFrame:
    """Per calendar day: tank state at the start and end of occupied operation, energies, heat
    pump, collapse, and the minutes the AHUs ran before occupancy (optimal start).

    Operation is the occupied period (the trace's ``occupied``: working day, ``start_hour`` to
    ``stop_hour``). Stratification counts as collapsed on a day when, at the end of operation,
    the bottom sensor reads within 2 K of the top one (the thermocline has left the tank) while
    the top is above 12 C.
    """
    dt_h = cfg.step_s / 3600.0
    names = [f.name for f in cfg.floors]
    rows = []
    for d, g in trace.groupby(trace.index.date):
        on = g["occupied"].to_numpy().astype(bool)
        fan = g["fan_on"].to_numpy().astype(bool)
        q_bldg = sum(g[f"q_coil_kw__{nm}"] for nm in names)
        row = {"date": d, "operating": bool(on.any())}
        row["precool_minutes"] = float((fan & ~on).sum() * cfg.step_s / 60.0)
        row["coil_energy_kwh"] = float(q_bldg.sum() * dt_h)
        row["discharge_kwh"] = float(g["q_tes_kw"].sum() * dt_h)
        row["charge_kwh"] = float(g["q_hp_kw"].sum() * dt_h)
        row["hp_electricity_kwh"] = float(g["p_hp_kw"].sum() * dt_h)
        row["hp_cop_mean"] = row["charge_kwh"] / row["hp_electricity_kwh"] if row["hp_electricity_kwh"] > 0 else np.nan
        row["peak_coil_building_kw"] = float(q_bldg.max())
        row["peak_coil_reference_kw"] = float(g[f"q_coil_kw__{cfg.reference_floor}"].max())
        if on.any():
            first = np.flatnonzero(on)[0]
            last = np.flatnonzero(on)[-1]
            row["t_tes_start_c"] = float(g["t_tes_avg_c"].iloc[first])
            row["t_tes_end_c"] = float(g["t_tes_avg_c"].iloc[last])
            top = float(g["t_tes_l01_c"].iloc[last])
            bot = float(g[f"t_tes_l{cfg.tank.n_sensors:02d}_c"].iloc[last])
            row["t_tes_out_end_c"] = float(g["t_tes_out_c"].iloc[last])
            row["t_tes_out_max_c"] = float(g["t_tes_out_c"].iloc[first:last + 1].max())
            row["collapsed"] = bool((top - bot) < 2.0 and top > 12.0)
            ref = cfg.reference_floor
            excess = g[f"t_ra_c__{ref}"].to_numpy()[on] - g["t_set_c"].to_numpy()[on]
            row["unmet_minutes_reference"] = int((excess > 0.5).sum() * cfg.step_s / 60.0)
        else:
            for key in ("t_tes_start_c", "t_tes_end_c", "t_tes_out_end_c", "t_tes_out_max_c"):
                row[key] = np.nan
            row["collapsed"] = False
            row["unmet_minutes_reference"] = 0
        rows.append(row)
    return pd.DataFrame(rows).set_index("date")

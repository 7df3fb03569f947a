"""Parameters of the virtual building, with their sources.

The building stands in for the paper's Seoul office (Oh, Kim & Kim 2026, §4,
Tables 1-3): five office floors, each with a constant-air-volume AHU whose coil
is rated 194 kW, all fed through one plate heat exchanger by one stratified
chilled-water tank of 273 m3, charged at night by a water-source heat pump.

Values that the paper gives are marked *paper*; the rest are engineering
choices for a Korean office of 2007 (envelope after the 2008 Korean building
energy code for the central region; gains after ASHRAE 90.1 / ISO 18523 office
profiles and ASHRAE Fundamentals ch. 18 load factors), sized so that the
day-ahead problem is not trivial (see the design's "Sizing the emulator"
targets and ``experiments/emulator_report.py``).

The nameplates stay the paper's (five floors on one 273 m3 tank, the 194 kW
coil with its flows, Tables 1-3). What brings the building into the paper's
regime (mean potential about 4.5 K, the reference coil near its rating on hot
days, stratification collapsing on high-load days) is the load and its
distribution, and the coil's condition:

* the instrumented reference floor (``FloorConfig`` defaults) is the densest,
  an open-plan floor at ASHRAE's heavy office densities with the outdoor air
  the Korean rule asks for them;
* the four other floors are lighter tenants (``_default_floors``): heavier
  loads on all five floors exhaust the tank every hot day;
* the coils are fouled (``CoilConfig.air_side_fouling_derate``,
  ``water_side_fouling_derate``): their UA is below the clean rating's, which
  lowers the limit temperature for the same load and lowers the coils' water
  temperature rise (more water through the tank for the same energy).

The values were set by measuring the emulator (July-August of ``seoul-tmyx``,
conventional 6 C charging); ``experiments/emulator_report.py`` reports the
resulting figures next to the targets.

Every field carries its unit in its name or docstring.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..psychrometrics import AIR_DENSITY_KG_M3, WATER_DENSITY_KG_M3  # noqa: F401  (the plant's constants)


@dataclass(frozen=True)
class FloorConfig:
    """One office floor: geometry, envelope, gains, and its AHU's air side."""

    name: str = "f3"
    """Floor label; the reference floor is the instrumented one."""
    floor_area_m2: float = 1700.0
    """Conditioned floor area [m2]."""
    height_m: float = 3.6
    """Floor-to-floor height [m]; the façade height."""
    room_height_m: float = 2.7
    """Floor-to-ceiling height [m]; sets the room-air volume."""
    facade_length_m: tuple[float, float, float, float] = (46.0, 37.0, 46.0, 37.0)
    """Façade lengths facing N, E, S, W [m]."""
    window_ratio: tuple[float, float, float, float] = (0.4, 0.4, 0.4, 0.4)
    """Window-to-wall ratio of the N, E, S, W façades [-]."""
    u_window_w_m2k: float = 2.4
    """Glazing U-value incl. frame [W/(m2 K)] (double low-e, 2007)."""
    g_window: float = 0.27
    """Total solar energy transmittance with interior blinds [-]."""
    u_wall_w_m2k: float = 0.47
    """Opaque wall U-value [W/(m2 K)] (2008 Korean code, central region)."""
    wall_absorptance: float = 0.6
    """Solar absorptance of the outer wall surface [-]."""
    h_out_w_m2k: float = 17.0
    """Outside surface film coefficient [W/(m2 K)] (ISO 6946 with wind)."""
    roof_area_m2: float = 0.0
    """Exposed roof area [m2]; only the top floor has one."""
    u_roof_w_m2k: float = 0.29
    """Roof U-value [W/(m2 K)]."""
    roof_absorptance: float = 0.7
    """Solar absorptance of the roof [-]."""
    wall_heat_capacity_kj_m2k: float = 250.0
    """Effective heat capacity of the exterior walls per façade area [kJ/(m2 K)] (concrete)."""
    mass_heat_capacity_kj_m2k: float = 120.0
    """Internal mass (slab, partitions) per floor area [kJ/(m2 K)], the part that
    exchanges heat within hours."""
    furniture_heat_capacity_kj_m2k: float = 12.0
    """Furniture and light contents lumped with the room air per floor area [kJ/(m2 K)]."""
    h_mass_w_m2k: float = 9.0
    """Convective-radiative conductance between room air and internal mass per floor area
    [W/(m2 K)]: about 3 m2 of slab, ceiling and partition surface per m2 of floor at
    3 W/(m2 K)."""
    h_wall_in_w_m2k: float = 7.7
    """Inside surface coefficient of the walls [W/(m2 K)] (ISO 6946)."""
    people_m2: float = 0.127
    """Peak occupant density [persons/m2]: one workstation per 7.9 m2, the denser of the two
    workstation spacings behind ASHRAE Fundamentals (2021) ch. 18's office-equipment load
    factors (the reference floor, open plan; the other floors are set in ``_default_floors``)."""
    people_sensible_w: float = 70.0
    """Sensible heat per occupant [W] (ASHRAE Fundamentals ch. 18, office work)."""
    people_latent_w: float = 45.0
    """Latent heat per occupant [W]."""
    lighting_w_m2: float = 10.8
    """Peak lighting power density [W/m2]: 1.0 W/ft2, the ASHRAE 90.1-2004/2007
    building-area allowance for offices, i.e. the fluorescent lighting of a building
    completed in 2007 (reference floor)."""
    equipment_w_m2: float = 11.0
    """Peak plug-load density [W/m2]: ASHRAE Fundamentals (2021) ch. 18 office-equipment
    load factor for 7.9 m2 per workstation, desktops with two screens, one printer per 8
    ("heavy"; reference floor)."""
    radiant_fraction: float = 0.5
    """Part of internal gains and transmitted solar that reaches the internal mass first [-]."""
    infiltration_ach: float = 0.25
    """Infiltration with the AHU off [1/h]; with the AHU on the floor is pressurised and
    infiltration drops to ``infiltration_on_fraction`` of it."""
    infiltration_on_fraction: float = 0.3
    """Infiltration with the AHU running, as a fraction of the unpressurised value [-]."""
    moisture_capacity_factor: float = 12.0
    """Effective moisture capacitance of the floor as a multiple of its room-air mass [-]
    (furnishings and finishes buffer vapour; a lumped moisture-buffering factor)."""
    gain_scale: float = 1.0
    """Multiplier on all internal gains of this floor [-]."""
    supply_air_m3h: float = 32820.0
    """Supply air flow, constant air volume [m3/h] (*paper*, Table 1)."""
    return_air_m3h: float = 30900.0
    """Return air flow [m3/h] (*paper*, Table 1)."""
    outdoor_air_fraction: float = 0.2
    """Minimum outdoor-air fraction of the supply [-]: 6,560 m3/h, 30 m3/h per occupant at the
    reference floor's peak density of 216 persons, i.e. the 29 m3/(h person) that the Korean
    rule on building services (건축물의 설비기준 등에 관한 규칙) asks of offices."""
    return_air_rise_k: float = 0.4
    """Return air above room air from lights in the ceiling plenum [K]."""
    supply_fan_rise_k: float = 0.5
    """Supply air warming through the (draw-through) supply fan [K]."""
    exhaust_fan_rise_k: float = 0.3
    """Exhaust air above return air through the return/exhaust fan [K]."""

    @property
    def supply_air_kgs(self) -> float:
        """Supply air mass flow [kg/s]."""
        return self.supply_air_m3h * AIR_DENSITY_KG_M3 / 3600.0


@dataclass(frozen=True)
class CoilConfig:
    """The AHU cooling coil: the paper's Table 1 rating and the rating point."""

    rated_capacity_kw: float = 194.0
    """Total capacity at the rating point [kW] (*paper*, Table 1)."""
    rated_water_kgh: float = 33600.0
    """Design water flow [kg/h] (*paper*, Table 1)."""
    rated_water_in_c: float = 7.0
    """Design water inlet [C] (*paper*, Table 1; 7/12 C)."""
    rated_air_in_c: float = 28.0
    """Entering (mixed) air dry bulb at the rating point [C] (an assumption: Korean
    design summer mixed-air state)."""
    rated_air_in_rh_pct: float = 58.0
    """Entering air relative humidity at the rating point [%]."""
    water_to_air_ua_ratio: float = 2.0
    """Water-side conductance over air-side conductance at design water flow [-]."""
    water_ua_exponent: float = 0.8
    """Exponent of water-side conductance on water flow (Dittus-Boelter) [-]."""
    valve_rangeability: float = 50.0
    """Equal-percentage valve rangeability R: flow fraction R**(x-1) [-]."""
    valve_authority: float = 0.5
    """Valve authority: installed characteristic of an equal-percentage valve [-]."""
    valve_hysteresis_pct: float = 1.5
    """Actuator dead band (backlash) [% stroke]; part of what makes the loop hunt."""
    air_side_fouling_derate: float = 0.10
    """Share of the clean air-side conductance lost to dust fouling of the fins in service [-].
    Pak, Baek & Groll (2003, KSME Int. J. 17(11) 1801-1811) measured 4-12 % less heat
    transfer on dust-fouled fin-and-tube coils (mostly a pressure-drop penalty); wet cooling
    coils hold dust better than dry ones, so the upper part of that range. The rating
    (``rated_capacity_kw``) stays the clean coil's, as coil ratings are."""
    water_side_fouling_derate: float = 0.30
    """Share of the clean water-side conductance lost to fouling in service [-]: a fouling
    resistance of 0.000088 m2 K/W (0.0005 h ft2 F/Btu, the minimum allowance for closed-system
    water in the handbooks' typical-fouling-factor tables; AHRI 550/590 rates new chiller
    evaporators at a fifth of it) in series with a tube-side film coefficient of about
    4,900 W/(m2 K) (Dittus-Boelter, water near 9 C at about 1.3 m/s in 14-mm tubes) keeps
    1/(1 + 4,900 x 0.000088) = 0.70 of it: an 18-year-old secondary loop that was never
    cleaned. Applied as a fixed share at every flow, which slightly overstates the loss at
    part flow (where the film resistance weighs more)."""


@dataclass(frozen=True)
class ControlConfig:
    """Room-temperature PI loop acting on the coil valve."""

    setpoint_c: float = 26.0
    """Occupied zone setpoint [C] (Korean public-office summer guidance)."""
    kp_per_k: float = 0.6
    """Proportional gain [valve fraction / K]."""
    ti_s: float = 480.0
    """Integral time [s]."""
    sensor_noise_k: float = 0.12
    """Standard deviation of the controller's return-air sensor [K]."""
    start_hour: float = 8.0
    """Occupancy start on working days [h]: the AHUs run from here at the latest."""
    stop_hour: float = 18.0
    """AHU stop on working days [h]."""
    optimal_start: bool = True
    """Start the AHUs early when the morning room air needs pulling down (an optimum start,
    ASHRAE Handbook HVAC Applications, ch. "Building operations"; Seem, Armstrong & Hancock
    1989). Off: the AHUs start at ``start_hour`` whatever the room temperature."""
    optimal_start_max_lead_h: float = 3.0
    """Earliest early start before ``start_hour`` [h] (05:00), inside the off-peak window."""
    optimal_start_rate_k_per_h: float = 1.5
    """Expected pull-down of the warmest floor's return air with the AHUs running [K/h]: the
    AHUs start when the hours left before occupancy fall to (warmest return air - setpoint -
    ``optimal_start_band_k``) / this rate."""
    optimal_start_band_k: float = 0.5
    """Return air within this of the setpoint at occupancy counts as pulled down [K]."""


@dataclass(frozen=True)
class TankConfig:
    """Stratified chilled-water tank with top and bottom diffusers."""

    volume_m3: float = 273.0
    """Net water volume [m3] (*paper*, Table 3)."""
    height_m: float = 7.0
    """Water height [m]; aspect ratio of a short vertical tank."""
    n_nodes: int = 40
    """Number of fully mixed layers [-]."""
    min_charge_c: float = 5.0
    """Lowest charge setpoint [C] (*paper*, Table 3)."""
    max_charge_c: float = 13.0
    """Highest charge setpoint [C] (*paper*, Table 3)."""
    discharge_limit_c: float = 17.0
    """Discharge limit [C] (*paper*): an outlet above it counts as an exhausted tank
    (reported; the coils go on receiving what the tank gives)."""
    effective_conductivity_w_mk: float = 2.0
    """Effective vertical conductivity: water 0.58 plus wall conduction and
    mixing [W/(m K)]."""
    inlet_mixing_nodes: int = 2
    """Layers over which an entering stream is mixed by its diffuser [-]."""
    loss_ua_w_k: float = 150.0
    """Standby heat gain of the insulated tank [W/K]."""
    ambient_c: float = 25.0
    """Air around the tank (plant room) [C]."""
    n_sensors: int = 16
    """Layer sensors, equally spaced from top to bottom (the BAS's TE1..TE16) [-]."""


@dataclass(frozen=True)
class HeatExchangerConfig:
    """Plate heat exchanger between the tank (primary) and the coils (secondary)."""

    ua_kw_k: float = 1500.0
    """Conductance [kW/K]; at the design secondary flow of five coils (46.7 kg/s) it gives
    an effectiveness of 0.88, an approach of about 0.7 K at a 6 K range."""
    loop_volume_m3: float = 4.0
    """Water in the secondary return header and piping, a mixed volume between the coil
    returns and the exchanger [m3]; it gives the loop its transport lag and its storage."""


@dataclass(frozen=True)
class HeatPumpConfig:
    """Water-source heat pump that charges the tank at night."""

    capacity_kw: float = 480.0
    """Cooling capacity at the evaporator [kW]."""
    max_flow_kgs: float = 40.0
    """Evaporator water flow limit [kg/s]."""
    window_start_hour: float = 22.0
    """Off-peak charging window start [h] (KEPCO general-service light-load hours)."""
    window_end_hour: float = 8.0
    """Off-peak charging window end [h]."""
    full_band_k: float = 0.3
    """Charging stops when the water drawn from the top is within this band of the
    setpoint [K]."""
    carnot_efficiency: float = 0.5
    """Second-law efficiency of the cycle [-]."""
    evaporator_approach_k: float = 2.0
    """Leaving chilled water minus evaporating temperature [K]."""
    condenser_approach_k: float = 3.0
    """Condensing minus leaving condenser water [K]."""
    condenser_water_range_k: float = 5.0
    """Condenser water temperature rise [K]."""
    tower_approach_k: float = 4.0
    """Cooling-tower leaving water above outdoor wet bulb [K]."""
    min_condenser_water_c: float = 18.0
    """Lowest condenser water the tower controls to [C]."""


@dataclass(frozen=True)
class BasConfig:
    """Sensors and the paper's preprocessing of 1-min samples to 5-min points."""

    noise_t_k: float = 0.1
    """Temperature sensor noise, standard deviation [K]."""
    noise_rh_pct: float = 1.0
    """Humidity sensor noise, standard deviation [% RH]."""
    noise_valve_pct: float = 0.3
    """Valve position feedback noise [% stroke]."""
    output_step_min: int = 5
    """Trend interval [min] (*paper*)."""


def _default_floors() -> tuple[FloorConfig, ...]:
    """The five floors on the tank: the instrumented reference floor ``f3`` (the
    ``FloorConfig`` defaults: the densest, an open-plan floor) and four lighter tenant floors.

    The tenant floors keep the first sizing's densities: 0.05 persons/m2 (the ASHRAE 62.1
    default for office space, 5 per 100 m2), 5 W/m2 of lighting, 6.5 W/m2 of plug loads and
    15 % outdoor air (4,900 m3/h, about 58 m3/h per occupant, twice the Korean rule's 29), and
    carry each a ``gain_scale`` 0.1 below the first sizing's (an assumption fitted to the
    design's sizing targets: with the reference floor this dense, the first sizing's tenant
    loads exhaust the tank on too many days; see the module docstring).
    """
    ref = FloorConfig(name="f3")
    tenant = replace(ref, people_m2=0.05, lighting_w_m2=5.0, equipment_w_m2=6.5, outdoor_air_fraction=0.15)
    return (
        # Floor 2 above the lobby, in the wing turned by 90 degrees: long façades east and
        # west, more infiltration, shaded by neighbours.
        replace(tenant, name="f2", facade_length_m=(37.0, 46.0, 37.0, 46.0), infiltration_ach=0.45,
                window_ratio=(0.35, 0.3, 0.35, 0.3), gain_scale=0.95),
        ref,
        # Floor 4: call-centre tenant, denser and with more equipment than the other tenants.
        replace(tenant, name="f4", people_m2=0.07, equipment_w_m2=8.5, gain_scale=0.9),
        # Floor 5: glassier west façade (meeting rooms).
        replace(tenant, name="f5", window_ratio=(0.4, 0.4, 0.45, 0.6), gain_scale=0.75),
        # Floor 6 (top): exposed roof, lighter internal load.
        replace(tenant, name="f6", roof_area_m2=1700.0, gain_scale=0.8, people_m2=0.045),
    )


@dataclass(frozen=True)
class BuildingConfig:
    """The whole virtual building."""

    floors: tuple[FloorConfig, ...] = field(default_factory=_default_floors)
    """The floors served by the tank; each has an AHU with the same coil."""
    reference_floor: str = "f3"
    """The instrumented floor whose BAS points are written."""
    coil: CoilConfig = field(default_factory=CoilConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    tank: TankConfig = field(default_factory=TankConfig)
    heat_exchanger: HeatExchangerConfig = field(default_factory=HeatExchangerConfig)
    heat_pump: HeatPumpConfig = field(default_factory=HeatPumpConfig)
    bas: BasConfig = field(default_factory=BasConfig)
    step_s: float = 60.0
    """Internal time step [s]."""

    @property
    def reference_index(self) -> int:
        names = [f.name for f in self.floors]
        return names.index(self.reference_floor)


CONVENTIONAL_CHARGE_C = 6.0
"""Conventional operation: one fixed charge setpoint for the season [C], 1 K below the
coil's 7 C design supply so that the plate heat exchanger's approach still delivers 7 C."""

"""The battery: an equivalent-circuit pack (Thevenin, one RC pair) with its cells' temperature,
integrated every step.

    v_term = S·OCV(soc) − i·R0(T) − v1,    v1' = i/C1(T) − v1/(R1(T)·C1(T)),
    soc' = −i / (3600·Q·f(T)),              m·c·T' = i²·R0(T) + v1²/R1(T) − h·A·(T − T_air)

with S cells in series, Q the capacity (Ah) and R0, R1, C1 the circuit at ``T_REF_C`` (25 °C, the
temperature datasheets give figures at), the open-circuit voltage per cell OCV(soc) a
piecewise-linear curve (its small temperature dependence, the entropic term, is left out), T
the cells' temperature and T_air the air's at the take-off point. The drawn charge counts
against the capacity the pack has at its temperature now, so ``soc`` is the fraction of the
charge the pack can still give.

The cold (docs/design.md, "The battery"):
- the resistances follow Arrhenius' law, R(T) = R(T_ref)·exp(Ea/R_gas·(1/T − 1/T_ref)) (T in
  kelvin): the series resistance with ``R0_ACTIVATION_J_MOL`` = 20 kJ/mol (the dependence of
  PyBaMM's example equivalent-circuit parameter set; it makes R0 2.9 times larger at −10 °C),
  the polarisation resistance with ``R1_ACTIVATION_J_MOL`` = 35 kJ/mol (the middle of the
  30–40 kJ/mol PVsyst's Li-ion model gives as usual, after Lundgren et al. 2016: charge
  transfer, which dominates in the cold, slows faster than ionic conduction), the pair's time
  constant R1·C1 held at its 25 °C value (as in PyBaMM's example set);
- the capacity is derated by f(T), the discharge capacity against temperature of a
  datasheet, Samsung SDI's INR18650-15L specification (§7.5, 10 A ≈ 6.7 C to 2.5 V, relative to
  25 °C): 60 % at −20 °C, 75 % at −10 °C, 80 % at 0 °C, 100 % at 25 and at 60 °C, straight lines
  between, held beyond the ends (``DERATING``);
- the cells warm by their own losses (i²·R0 and the pair's v1²/R1) and exchange heat with
  the air through ``PackSpec.heat_transfer_w_k``, with the pack's thermal mass
  ``PackSpec.heat_capacity_j_k``, integrated exactly every ``THERMAL_EVERY`` steps for the
  heat of those steps held over them;
- at take-off the cells are at the air's temperature, or at ``PackSpec.preheat_c`` if the pack
  warms itself before take-off and the air is colder (its charge at take-off is the one given:
  the heating came before it).

v1 is integrated exactly over a step for a current held through it. The current is drawn by
the motors (their electrical power through the ESCs' efficiency) and the avionics:
i = (Σ V_motor·I_motor / η_esc + P_avionics) / v_term, with the terminal voltage of the step
before. The terminal voltage goes back into the motors (``Quadcopter``): a sagging pack gives
less thrust for the same command. A pack built without an air temperature stays at 25 °C (the
circuit as given, no thermal model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from itertools import pairwise

from psoba.errors import InputError, require_numbers

OCV_TABLE_POINTS = 1001  # the curve resampled uniformly in soc for a lookup without search
T_REF_C = 25.0
KELVIN = 273.15
GAS_J_MOL_K = 8.314
R0_ACTIVATION_J_MOL = 20_000.0
R1_ACTIVATION_J_MOL = 35_000.0
# (°C, capacity relative to 25 °C): Samsung SDI INR18650-15L specification, §7.5
DERATING = ((-20.0, 0.60), (-10.0, 0.75), (0.0, 0.80), (25.0, 1.00), (60.0, 1.00))
THERMAL_EVERY = 50  # physics steps between updates of the cells' temperature and the circuit
# the time constant of the voltage a battery monitor acts on: PX4's battery library low-passes
# the pack's voltage with 1 s; the least of that voltage is the flight's lowest voltage, which a
# step's inrush at spin-up (a stalled motor's current for a few milliseconds) does not set
VOLTAGE_FILTER_S = 1.0


def arrhenius(temperature_c: float, activation_j_mol: float) -> float:
    """R(T) / R(T_REF_C) for a resistance of this activation energy."""
    inv = 1.0 / (temperature_c + KELVIN) - 1.0 / (T_REF_C + KELVIN)
    return math.exp(activation_j_mol / GAS_J_MOL_K * inv)


def capacity_factor(temperature_c: float) -> float:
    """The capacity at ``temperature_c`` over the capacity at 25 °C (``DERATING``)."""
    if temperature_c <= DERATING[0][0]:
        return DERATING[0][1]
    for (t0, f0), (t1, f1) in pairwise(DERATING):
        if temperature_c <= t1:
            return f0 + (temperature_c - t0) / (t1 - t0) * (f1 - f0)
    return DERATING[-1][1]


@dataclass(frozen=True)
class PackSpec:
    """A battery pack: its cells, capacity, circuit (at 25 °C), heat and where its figures come
    from."""

    name: str
    source: str
    cells: int
    capacity_ah: float
    r0_ohm: float
    r1_ohm: float
    c1_f: float
    ocv_soc: tuple[float, ...]  # increasing, from 0 to 1
    ocv_cell_v: tuple[float, ...]
    mass_kg: float
    esc_efficiency: float = 0.95
    avionics_w: float = 10.0
    specific_heat_j_kg_k: float = 1000.0  # the whole pack's
    surface_m2: float = 0.05  # its outer surface
    heat_transfer_w_m2_k: float = 10.0  # to the air around it
    preheat_c: float | None = None  # it warms itself to this before take-off when colder

    def __post_init__(self) -> None:
        require_numbers(
            self,
            ["capacity_ah", "r0_ohm", "r1_ohm", "c1_f", "mass_kg", "esc_efficiency",
             "specific_heat_j_kg_k", "surface_m2", "heat_transfer_w_m2_k"],
            positive=True,
            label="battery",
        )  # fmt: skip
        require_numbers(self, ["avionics_w"], label="battery")
        if self.preheat_c is not None:
            require_numbers(self, ["preheat_c"], label="battery")
        if (
            len(self.ocv_soc) != len(self.ocv_cell_v)
            or self.ocv_soc[0] != 0
            or self.ocv_soc[-1] != 1
        ):
            raise InputError(f"battery {self.name}: the OCV curve must run from soc 0 to 1")

    @property
    def full_v(self) -> float:
        return self.cells * self.ocv_cell_v[-1]

    @property
    def energy_wh(self) -> float:
        """Energy from full to empty at the open-circuit voltage (no losses) at 25 °C, Wh."""
        e = 0.0
        for k in range(len(self.ocv_soc) - 1):
            ds = self.ocv_soc[k + 1] - self.ocv_soc[k]
            e += ds * 0.5 * (self.ocv_cell_v[k] + self.ocv_cell_v[k + 1])
        return e * self.cells * self.capacity_ah

    @property
    def heat_capacity_j_k(self) -> float:
        """The pack's thermal mass m·c, J/K."""
        return self.mass_kg * self.specific_heat_j_kg_k

    @property
    def heat_transfer_w_k(self) -> float:
        """Its heat transfer to the air h·A, W/K."""
        return self.surface_m2 * self.heat_transfer_w_m2_k

    def takeoff_temperature_c(self, air_c: float) -> float:
        """The cells' temperature at take-off in air at ``air_c``: the air's, or the preheat's
        if the pack warms itself and the air is colder."""
        if self.preheat_c is not None and air_c < self.preheat_c:
            return self.preheat_c
        return air_c

    def circuit(self, temperature_c: float) -> tuple[float, float, float, float]:
        """(R0 Ω, R1 Ω, C1 F, capacity Ah) at ``temperature_c``."""
        r1 = self.r1_ohm * arrhenius(temperature_c, R1_ACTIVATION_J_MOL)
        return (
            self.r0_ohm * arrhenius(temperature_c, R0_ACTIVATION_J_MOL),
            r1,
            self.r1_ohm * self.c1_f / r1,
            self.capacity_ah * capacity_factor(temperature_c),
        )

    def ocv_v(self, soc: float) -> float:
        """Open-circuit voltage of the pack at ``soc`` (clipped to [0, 1])."""
        s = min(max(soc, 0.0), 1.0)
        xs, ys = self.ocv_soc, self.ocv_cell_v
        for k in range(len(xs) - 1):
            if s <= xs[k + 1]:
                t = (s - xs[k]) / (xs[k + 1] - xs[k])
                return self.cells * (ys[k] + t * (ys[k + 1] - ys[k]))
        return self.cells * ys[-1]

    def as_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["ocv_soc"], d["ocv_cell_v"] = list(self.ocv_soc), list(self.ocv_cell_v)
        d["full_v"], d["energy_wh"] = self.full_v, self.energy_wh
        d["heat_capacity_j_k"], d["heat_transfer_w_k"] = (
            self.heat_capacity_j_k,
            self.heat_transfer_w_k,
        )
        return d


class Battery:
    """A pack's state, stepped at ``dt`` by :meth:`step` from the motors' electrical power.

    ``air_temperature_c``: the air at the take-off point, °C; None: the pack held at 25 °C (its
    circuit as given, no thermal model).
    """

    def __init__(
        self, spec: PackSpec, dt: float, soc: float = 1.0, air_temperature_c: float | None = None
    ) -> None:
        if not (isinstance(soc, int | float) and not isinstance(soc, bool)) or not 0 < soc <= 1:
            raise InputError(f"battery_soc = {soc!r} must be a number in (0, 1]")
        self.spec, self.dt = spec, dt
        self.air_temperature_c = air_temperature_c
        self.thermal = air_temperature_c is not None
        self._tau = spec.r1_ohm * spec.c1_f  # R1·C1, held at its 25 °C value
        n = OCV_TABLE_POINTS - 1
        self._ocv = [spec.ocv_v(k / n) for k in range(n + 1)] + [spec.full_v]
        self._n = n
        self._inv_eta = 1.0 / spec.esc_efficiency
        self._vf_decay = math.exp(-dt / VOLTAGE_FILTER_S)
        self._vf_held = (1, self._vf_decay)  # (steps, decay over them) of the last draw
        self._thermal_dt = THERMAL_EVERY * dt
        self._cooling = math.exp(
            -self._thermal_dt * spec.heat_transfer_w_k / spec.heat_capacity_j_k
        )
        self.reset(soc)

    def reset(self, soc: float) -> None:
        """Back to the take-off: charge ``soc``, the cells at their take-off temperature."""
        self.soc0 = soc
        self.soc = soc
        self.v1 = 0.0
        self.current_a = 0.0
        self.energy_j = 0.0
        air = self.air_temperature_c
        self.temperature_c = self.spec.takeoff_temperature_c(air) if air is not None else T_REF_C
        self.takeoff_temperature_c = self.temperature_c
        self._heat_j = 0.0
        self._k = 0
        self._set_circuit()
        self.voltage_v = self.ocv()
        self.filtered_v = self.voltage_v  # through VOLTAGE_FILTER_S
        self.min_voltage_v = self.voltage_v  # the least filtered voltage

    def _set_circuit(self) -> None:
        """The circuit's coefficients at the cells' temperature now."""
        if self.thermal:
            self._r0, self._r1, _, capacity = self.spec.circuit(self.temperature_c)
        else:  # exactly the figures given
            self._r0, self._r1, capacity = self.spec.r0_ohm, self.spec.r1_ohm, self.spec.capacity_ah
        self.q_as = capacity * 3600.0
        self._decay = math.exp(-self.dt / self._tau)
        self._gain = self._r1 * (1.0 - self._decay)

    @property
    def capacity_ah(self) -> float:
        """The capacity at the cells' temperature now, Ah."""
        return self.q_as / 3600.0

    @property
    def r0_ohm(self) -> float:
        return self._r0

    @property
    def r1_ohm(self) -> float:
        return self._r1

    def ocv(self) -> float:
        f = self.soc * self._n
        if f <= 0.0:
            return self._ocv[0]
        k = int(f)
        o = self._ocv
        return o[k] + (f - k) * (o[k + 1] - o[k])

    def step(self, motor_power_w: float, steps: int = 1) -> float:
        """Draw the motors' electrical power (W, ≥ 0) and the avionics' for ``steps`` steps
        (the circuit's relaxation exact over them); returns the terminal voltage."""
        dt = self.dt * steps
        decay = self._decay if steps == 1 else self._decay**steps
        p = motor_power_w * self._inv_eta + self.spec.avionics_w
        i = p / self.voltage_v if self.voltage_v > 1e-3 else 0.0
        self.v1 = self.v1 * decay + self._r1 * (1.0 - decay) * i
        self.soc -= i * dt / self.q_as
        v = self.ocv() - i * self._r0 - self.v1
        self.voltage_v = v if v > 0.0 else 0.0
        self.current_a = i
        self.energy_j += self.voltage_v * i * dt
        if steps != self._vf_held[0]:
            self._vf_held = (steps, self._vf_decay**steps)
        fv = self.voltage_v + (self.filtered_v - self.voltage_v) * self._vf_held[1]
        self.filtered_v = fv
        if fv < self.min_voltage_v:
            self.min_voltage_v = fv
        if self.thermal:
            self._heat_j += (i * i * self._r0 + self.v1 * self.v1 / self._r1) * dt
            self._k += steps
            if self._k >= THERMAL_EVERY:
                self._warm()
        return self.voltage_v

    def _warm(self) -> None:
        """The cells' temperature after ``THERMAL_EVERY`` steps with their heat held over them
        (exact for the first-order heat balance), and the circuit at it."""
        spec = self.spec
        settled = self.air_temperature_c + self._heat_j / self._thermal_dt / spec.heat_transfer_w_k
        self.temperature_c = settled + (self.temperature_c - settled) * self._cooling
        self._heat_j = 0.0
        self._k = 0
        self._set_circuit()

    @property
    def empty(self) -> bool:
        return self.soc <= 0.0

    @property
    def energy_used_wh(self) -> float:
        return self.energy_j / 3600.0

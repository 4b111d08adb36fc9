"""The flight log: time-major arrays (after RotorPy's ``simulate``), filled in place as it flies."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .exits import ExitStatus
from .trajectory import Reference

if TYPE_CHECKING:
    from .controller import Diagnostics
    from .trajectory import ReferencePoint
    from .vehicle import State

# the logged arrays: name → columns (0: one value per sample), dtype
FIELDS: dict[str, tuple[int, type]] = {
    "t": (0, float),
    "pos": (3, float),
    "vel": (3, float),
    "att": (3, float),
    "rates": (3, float),
    "pos_sp": (3, float),
    "vel_sp": (3, float),
    "att_sp": (3, float),
    "rate_sp": (3, float),
    "esc": (4, float),
    "thrust_sp_n": (0, float),
    "terrain_m": (0, float),
    "wind": (3, float),
    "tilt_limited": (0, bool),
    "thrust_capped": (0, bool),
    "motor_saturated": (0, bool),
    "battery_soc": (0, float),
    "battery_v": (0, float),
    "battery_a": (0, float),
}
# the estimate the controller flew on, its 1σ, and the NEES of its error (with sensors only)
NAV_FIELDS: dict[str, tuple[int, type]] = {
    "est_pos": (3, float),
    "est_vel": (3, float),
    "est_att": (3, float),
    "est_sigma_pos": (3, float),
    "est_sigma_vel": (3, float),
    "est_sigma_att": (3, float),
    "nees": (0, float),
}
NEES_DOF = 9  # position, velocity, attitude
# the most of the flight one position axis may spend beyond its 3 sigma for the filter to be
# consistent (0.27 % for a Gaussian error; the errors of one flight are correlated in time)
BEYOND_3SIGMA_MAX = 0.05


@dataclass(frozen=True, eq=False)
class FlightLog:
    """A flight, time-major, sampled at ``log_hz``.

    Arrays (K = samples): t (K,) s; pos, vel (K, 3) ENU m, m/s; att (K, 3) roll, pitch, yaw rad
    (ZYX, FLU body in ENU); rates (K, 3) p, q, r rad/s (FLU); pos_sp, vel_sp (K, 3) the
    reference; att_sp (K, 3), rate_sp (K, 3) the controller's setpoints; esc (K, 4) FR, AL, FL, AR
    commands; thrust_sp_n (K,); terrain_m (K,) ground height under the vehicle; wind (K, 3) ENU
    m/s; tilt_limited, thrust_capped (the collective at its thrust cap: the thrust ran out),
    motor_saturated (K,) bool; battery_soc (K,) the pack's state of charge,
    battery_v (K,) its terminal voltage V, battery_a (K,) its current A (nan without a battery).
    Scalars: status, message, seed, duration_s (simulated), steps, motor_saturation_frac and
    tilt_limit_frac (over every step, not only logged ones), wall_time_s, rate_hz;
    energy_used_wh (from the pack, at its terminals), battery_remaining_frac (its state of
    charge at the end), min_battery_voltage_v (the least terminal voltage through a 1 s low-pass,
    ``flightsim.battery.VOLTAGE_FILTER_S``, the voltage a battery monitor acts on),
    battery_temperature_c and battery_takeoff_temperature_c (its cells' at the end and at
    take-off).

    Navigation: ``sensors`` the profile flown (``flightsim.sensors``); est_pos, est_vel (K, 3)
    ENU and est_att (K, 3) roll, pitch, yaw: the estimate the controller flew on (the truth for
    ``ideal``); est_sigma_pos, est_sigma_vel (K, 3) ENU and est_sigma_att (K, 3) about the ENU
    axes: the filter's 1σ (NaN for ``ideal``); nees (K,) the normalised estimation error
    squared of position, velocity and attitude (9 degrees of freedom; NaN for ``ideal``).
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    att: np.ndarray
    rates: np.ndarray
    pos_sp: np.ndarray
    vel_sp: np.ndarray
    att_sp: np.ndarray
    rate_sp: np.ndarray
    esc: np.ndarray
    thrust_sp_n: np.ndarray
    terrain_m: np.ndarray
    wind: np.ndarray
    tilt_limited: np.ndarray
    thrust_capped: np.ndarray
    motor_saturated: np.ndarray
    battery_soc: np.ndarray
    battery_v: np.ndarray
    battery_a: np.ndarray
    status: ExitStatus
    message: str
    seed: int
    duration_s: float
    steps: int
    motor_saturation_frac: float
    tilt_limit_frac: float
    wall_time_s: float
    rate_hz: float
    reference: Reference = field(repr=False)
    energy_used_wh: float = float("nan")
    battery_remaining_frac: float = float("nan")
    min_battery_voltage_v: float = float("nan")
    battery_temperature_c: float = float("nan")
    battery_takeoff_temperature_c: float = float("nan")
    sensors: str = "ideal"
    est_pos: np.ndarray | None = field(default=None, repr=False)
    est_vel: np.ndarray | None = field(default=None, repr=False)
    est_att: np.ndarray | None = field(default=None, repr=False)
    est_sigma_pos: np.ndarray | None = field(default=None, repr=False)
    est_sigma_vel: np.ndarray | None = field(default=None, repr=False)
    est_sigma_att: np.ndarray | None = field(default=None, repr=False)
    nees: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        # flown on the truth: the estimate is the truth, with no σ
        for est, truth in (("est_pos", self.pos), ("est_vel", self.vel), ("est_att", self.att)):
            if getattr(self, est) is None:
                object.__setattr__(self, est, truth.copy())
        for name in ("est_sigma_pos", "est_sigma_vel", "est_sigma_att"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(self.pos.shape, np.nan))
        if self.nees is None:
            object.__setattr__(self, "nees", np.full(len(self.t), np.nan))

    @property
    def tilt(self) -> np.ndarray:
        """(K,) angle between the body's z axis and the vertical, rad."""
        return np.arccos(np.clip(np.cos(self.att[:, 0]) * np.cos(self.att[:, 1]), -1.0, 1.0))

    @property
    def thrust_limit_frac(self) -> float:
        """The share of the logged samples with the collective at its thrust cap (0 for none)."""
        return float(np.mean(self.thrust_capped)) if len(self.thrust_capped) else 0.0

    @property
    def clearance(self) -> np.ndarray:
        return self.pos[:, 2] - self.terrain_m

    def attitude_error(self) -> np.ndarray:
        """(K, 3) the estimate's attitude error, a rotation vector about the ENU axes (rad):
        the rotation from the estimated to the true body attitude."""
        from scipy.spatial.transform import Rotation

        true = Rotation.from_euler("ZYX", self.att[:, ::-1])
        est = Rotation.from_euler("ZYX", self.est_att[:, ::-1])
        return (true * est.inv()).as_rotvec()

    def nav_summary(self) -> dict | None:
        """The navigation's figures over the flight (None when flown on the truth).

        Errors are estimate − truth at the logged samples. NEES: the normalised estimation
        error squared of position, velocity and attitude (9 degrees of freedom) at each logged
        sample; ``nees_bounds`` the two-sided 95 % chi-square interval of one sample;
        ``nees_in_bounds_frac`` the share of samples inside it; ``beyond_3sigma_frac`` the share
        of samples with each position axis's error (east, north, up) beyond its own 3σ;
        ``consistent``: the time-averaged NEES inside that interval (the errors of one flight are
        correlated over the whole flight, so the average is taken as one sample: a conservative
        test, see docs/design.md) and no position axis beyond its 3σ for more than
        ``BEYOND_3SIGMA_MAX`` of the flight (the 9-degree NEES can hide one axis that is off).
        """
        if self.sensors == "ideal":
            return None
        from scipy.stats import chi2

        dp = self.est_pos - self.pos
        dv = self.est_vel - self.vel
        datt = self.attitude_error()
        lo, hi = (float(v) for v in chi2.ppf([0.025, 0.975], NEES_DOF))
        nees = self.nees[np.isfinite(self.nees)]
        mean = float(nees.mean()) if nees.size else float("nan")
        inside = float(np.mean((nees >= lo) & (nees <= hi))) if nees.size else float("nan")
        n = len(self.t)
        sig = self.est_sigma_pos
        ok = np.isfinite(sig).all(axis=1) & np.isfinite(dp).all(axis=1) if n else np.zeros(0, bool)
        beyond = np.mean(np.abs(dp[ok]) > 3.0 * sig[ok], axis=0) if ok.any() else np.zeros(3)
        return {
            "rms_position_error_m": float(np.sqrt(np.mean(np.sum(dp**2, axis=1)))) if n else 0.0,
            "max_horizontal_error_m": float(np.max(np.hypot(dp[:, 0], dp[:, 1]), initial=0.0)),
            "max_vertical_error_m": float(np.max(np.abs(dp[:, 2]), initial=0.0)),
            "rms_velocity_error_mps": float(np.sqrt(np.mean(np.sum(dv**2, axis=1)))) if n else 0.0,
            "max_attitude_error_deg": float(
                np.degrees(np.max(np.linalg.norm(datt, axis=1), initial=0.0))
            ),
            "nees_mean": mean,
            "nees_in_bounds_frac": inside,
            "nees_bounds": [lo, hi],
            "beyond_3sigma_frac": [float(v) for v in beyond],
            "consistent": bool(lo <= mean <= hi and beyond.max() <= BEYOND_3SIGMA_MAX),
        }


class LogBuffer:
    """The arrays of a :class:`FlightLog`, preallocated for ``capacity`` samples and written one
    sample at a time by :meth:`write`; :meth:`arrays` gives the part written."""

    def __init__(self, capacity: int, nav: bool = False) -> None:
        self.n = 0
        self.data = {
            name: np.zeros((capacity, cols) if cols else capacity, dtype=dtype)
            for name, (cols, dtype) in FIELDS.items()
        }
        # written through memoryviews of the arrays: a Python float goes in at half the cost
        self._views = tuple(memoryview(a) for a in self.data.values())
        self.nav = {
            name: np.full((capacity, cols) if cols else capacity, np.nan, dtype=dtype)
            for name, (cols, dtype) in NAV_FIELDS.items()
        } if nav else {}  # fmt: skip
        self._nav_views = tuple(memoryview(a) for a in self.nav.values())

    def write_nav(self, est: State, sigma: tuple[float, ...], nees: float) -> None:
        """The estimate, its 1σ (9 values: position, velocity, attitude) and its NEES, for the
        sample the next :meth:`write` writes."""
        j = self.n
        pos, vel, att, s_pos, s_vel, s_att, ne = self._nav_views
        pos[j, 0], pos[j, 1], pos[j, 2] = est.x, est.y, est.z
        vel[j, 0], vel[j, 1], vel[j, 2] = est.vx, est.vy, est.vz
        att[j, 0], att[j, 1], att[j, 2] = est.roll, est.pitch, est.yaw
        s_pos[j, 0], s_pos[j, 1], s_pos[j, 2] = sigma[0:3]
        s_vel[j, 0], s_vel[j, 1], s_vel[j, 2] = sigma[3:6]
        s_att[j, 0], s_att[j, 1], s_att[j, 2] = sigma[6:9]
        ne[j] = nees

    def write(
        self,
        t: float,
        s: State,
        ref: ReferencePoint,
        d: Diagnostics,
        u: tuple[float, ...],
        ground_m: float,
        wind: tuple[float, float, float],
        battery: tuple[float, float, float] = (float("nan"),) * 3,
    ) -> None:
        """The next sample: the state, the reference point flown to, the controller's setpoints
        and commands, the ground under the vehicle and the wind."""
        j = self.n
        (
            tt,
            pos,
            vel,
            att,
            rates,
            pos_sp,
            vel_sp,
            att_sp,
            rate_sp,
            esc,
            thrust,
            terrain,
            w,
            tilt_limited,
            thrust_capped,
            motor_saturated,
            b_soc,
            b_v,
            b_a,
        ) = self._views
        tt[j] = t
        pos[j, 0], pos[j, 1], pos[j, 2] = s.x, s.y, s.z
        vel[j, 0], vel[j, 1], vel[j, 2] = s.vx, s.vy, s.vz
        att[j, 0], att[j, 1], att[j, 2] = s.roll, s.pitch, s.yaw
        rates[j, 0], rates[j, 1], rates[j, 2] = s.p, s.q, s.r
        pos_sp[j, 0], pos_sp[j, 1], pos_sp[j, 2] = ref.pos
        vel_sp[j, 0], vel_sp[j, 1], vel_sp[j, 2] = ref.vel
        att_sp[j, 0], att_sp[j, 1], att_sp[j, 2] = d.roll_sp, d.pitch_sp, d.yaw_sp
        rate_sp[j, 0], rate_sp[j, 1], rate_sp[j, 2] = d.p_sp, d.q_sp, d.r_sp
        esc[j, 0], esc[j, 1], esc[j, 2], esc[j, 3] = u
        thrust[j] = d.thrust_sp_n
        terrain[j] = ground_m
        w[j, 0], w[j, 1], w[j, 2] = wind
        tilt_limited[j] = d.tilt_limited
        thrust_capped[j] = d.thrust_capped
        motor_saturated[j] = d.motor_saturated
        b_soc[j], b_v[j], b_a[j] = battery
        self.n = j + 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The samples written, one array per field (copies, trimmed to length)."""
        out = {name: a[: self.n].copy() for name, a in self.data.items()}
        out.update({name: a[: self.n].copy() for name, a in self.nav.items()})
        return out

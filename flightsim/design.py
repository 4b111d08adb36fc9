"""The linear design model of the whole cascade, and its margins where the loop really breaks.

One ``control.interconnect`` of the controller as built and the identified plant, linearised at
hover, in discrete time at the controller's step:

    position P (+ velocity feed-forward)           ┐ computed at 100 Hz, held: (1 + … + z⁻⁴)/5
    → velocity PI, D on the filtered measurement   │
    → thrust vector (pitch = aₓ/g, roll = −a_y/g,  │
      collective = m·a_z / 4T′(u_hover))           ┘
    → attitude P (yaw: P + yaw-rate feed-forward)    computed at 250 Hz, held: (1 + z⁻¹)/2
    → body-rate PI, D on the measurement (backward difference), every step
    → mixer → ESC inputs (FR, AL, FL, AR) ─╳─ plant
    plant: ESC → channels (the mixer's inverse) → motor lag and transport delay (zero-order hold,
           the delay discretised exactly) → body rates → attitude → velocity → position;
           yaw: the reaction torque's lead/lag (k_yaw_0 at once, k_yaw steady)
    sensors: the state as the controller gets it, ``SENSE_DELAY_STEPS`` steps old

The plant is the one identified, in its air: the collective is found for the air the vehicle is
in, so its loop is the same in any air; the torque channels' gain is ρ/ρ₀·T′(u there)/T′(u₀) of
the model's (0.85 at 4000 m: docs/design.md, "The controller", its paragraph "The air").

The loop is broken at ╳, the plant input, with every other loop closed. Margins are given per
channel at the mixer input (roll, pitch, yaw torque and collective; the linearised axes are
decoupled, so each channel's loop is exactly the loop at a time with the others closed) and, at
the ESC inputs, as the disk margin against a full-block perturbation of all four motors at once.
The design targets are stated there (``TARGETS``). The delay margin is the smallest phase margin
over its crossover frequency: the extra ESC delay (the same on every motor) the loop bears.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .controller import Controller, Gains, Plant
from .frames import G

SENSE_DELAY_STEPS = 0  # fly() hands the controller the state read after the last physics step
CHANNELS = ("roll", "pitch", "yaw", "collective")
# ESC input (FR, AL, FL, AR) per unit of each channel: roll and pitch torque, yaw torque, thrust
MIXER = np.array(
    [[-1.0, -1.0, -1.0, 1.0], [1.0, 1.0, -1.0, 1.0], [1.0, -1.0, 1.0, 1.0], [-1.0, 1.0, 1.0, 1.0]]
)
LOOPS = ("rate", "attitude", "velocity", "position")


@dataclass(frozen=True)
class Targets:
    """Design targets at the plant input, every loop closed."""

    phase_margin_deg: float = 45.0
    gain_margin_db: float = 6.0
    delay_margin_s: float = 0.020


TARGETS = Targets()


@dataclass(frozen=True)
class Margins:
    """Margins of one loop broken at one point (gain margins in dB, both ways)."""

    gain_margin_db: float  # gain increase to instability
    gain_reduction_db: float  # gain decrease to instability (inf: none)
    phase_margin_deg: float
    crossover_rad_s: float
    delay_margin_s: float
    disk_margin: float  # α of the balanced (skew 0) disk
    disk_gain_margin_db: float
    disk_phase_margin_deg: float

    def meets(self, t: Targets = TARGETS) -> bool:
        return (
            self.phase_margin_deg >= t.phase_margin_deg
            and min(self.gain_margin_db, self.gain_reduction_db) >= t.gain_margin_db
            and self.delay_margin_s >= t.delay_margin_s
        )


# ------------------------------------------------------------------ the plant
def zoh_delayed(A, B, C, dt: float, delay_s: float):
    """Exact zero-order-hold discretisation of ẋ = Ax + Bu(t − delay), y = Cx.

    With delay = (n + f)·dt, 0 ≤ f < 1: x⁺ = Φx + Γ_b·u[k−n] + Γ_a·u[k−n−1] (Franklin, Powell);
    the delayed inputs are states of the result.
    """
    import control as ct

    A, B, C = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C))
    n_x = A.shape[0]
    n = math.floor(delay_s / dt + 1e-9)
    f = delay_s / dt - n

    def phi_gamma(h):
        M = np.zeros((n_x + 1, n_x + 1))
        M[:n_x, :n_x], M[:n_x, n_x:] = A * h, B * h
        E = expm(M)
        return E[:n_x, :n_x], E[:n_x, n_x:]

    Phi, _ = phi_gamma(dt)
    Phi_b, Gam_b = phi_gamma((1.0 - f) * dt)
    _, Gam_f = phi_gamma(f * dt)
    Gam_a = Phi_b @ Gam_f
    m = n + 1  # a shift register u[k−1] … u[k−n−1]
    Ad = np.zeros((n_x + m, n_x + m))
    Bd = np.zeros((n_x + m, 1))
    Ad[:n_x, :n_x] = Phi
    Ad[:n_x, n_x + m - 1 : n_x + m] = Gam_a
    if n == 0:
        Bd[:n_x] = Gam_b
    else:
        Ad[:n_x, n_x + n - 1 : n_x + n] += Gam_b
    Bd[n_x, 0] = 1.0
    for i in range(1, m):
        Ad[n_x + i, n_x + i - 1] = 1.0
    Cd = np.hstack([C, np.zeros((C.shape[0], m))])
    return ct.ss(Ad, Bd, Cd, np.zeros((C.shape[0], 1)), dt)


def plant_model(plant: Plant, dt: float):
    """ESC inputs (deviations from hover) → the state, linearised at hover, discrete at ``dt``."""
    import control as ct

    tau = plant.motor_tau_s
    k_z = 4.0 * plant.thrust_slope_n / plant.mass_kg
    parts = []
    # roll: p, roll, vy, y (a_y = −g·roll);  pitch: q, pitch, vx, x (aₓ = g·pitch)
    for name, k, out, sign in (
        ("roll", plant.k_roll, ("p", "roll", "vy", "y"), -G),
        ("pitch", plant.k_pitch, ("q", "pitch", "vx", "x"), G),
    ):
        A = np.zeros((5, 5))
        A[0, 0] = -1.0 / tau
        A[1, 0], A[2, 1], A[3, 2], A[4, 3] = k, 1.0, sign, 1.0
        B = [[1.0 / tau], [0], [0], [0], [0]]
        sys = zoh_delayed(A, B, np.eye(5)[1:], dt, plant.delay_s)
        parts.append(ct.ss(sys, inputs=f"d_{name}", outputs=list(out), name=f"plant_{name}"))
    # yaw: ṙ = k_yaw_0·u + (k_yaw − k_yaw_0)·l, l the motors' lag
    A = np.array([[-1.0 / tau, 0, 0], [plant.k_yaw - plant.k_yaw_0, 0, 0], [0, 1.0, 0]])
    B = [[1.0 / tau], [plant.k_yaw_0], [0]]
    sys = zoh_delayed(A, B, np.eye(3)[1:], dt, plant.yaw_delay_s)
    parts.append(ct.ss(sys, inputs="d_yaw", outputs=["r", "yaw"], name="plant_yaw"))
    A = np.array([[-1.0 / tau, 0, 0], [k_z, 0, 0], [0, 1.0, 0]])
    sys = zoh_delayed(A, [[1.0 / tau], [0], [0]], np.eye(3)[1:], dt, plant.delay_s)
    parts.append(ct.ss(sys, inputs="d_collective", outputs=["vz", "z"], name="plant_z"))
    demix = ct.ss(
        [],
        [],
        [],
        MIXER.T / 4.0,
        inputs=[f"esc{i}" for i in range(4)],
        outputs=[f"d_{c}" for c in CHANNELS],
        name="demix",
    )
    return [demix, *parts]


STATE = ("p", "q", "r", "roll", "pitch", "yaw", "vx", "vy", "vz", "x", "y", "z")


# ------------------------------------------------------------------ the controller as built
def _tf(num, den, dt, i, o):
    import control as ct

    return ct.tf(num, den, dt, inputs=i, outputs=o)


def _hold(n: int, dt, i, o):
    """A value computed every n steps and held: (1 + z⁻¹ + … + z⁻⁽ⁿ⁻¹⁾)/n."""
    return _tf([1.0] * n, [float(n)] + [0.0] * (n - 1), dt, i, o)


def controller_model(
    plant: Plant, gains: Gains, dt: float, closed=LOOPS, sense_steps=SENSE_DELAY_STEPS
):
    """The cascade's blocks (discrete at ``dt``); loops not in ``closed`` have their feedback cut.

    Signals: ``<state>_m`` measured; ``vs_<axis>`` velocity setpoints; ``roll_sp``, ``pitch_sp``,
    ``u_collective`` (the held outputs of the 100 Hz loops); ``p_sp``, ``q_sp``, ``r_sp`` (held
    outputs of the attitude loop); ``u_<channel>`` the mixer's inputs; ``cmd0``–``cmd3`` its outputs.
    """
    import control as ct

    c = Controller(plant, gains, dt=dt)
    n_pos, n_att = c.pos_every, c.att_every
    on = {k: (1.0 if k in closed else 0.0) for k in LOOPS}
    g = gains
    blocks = []
    for s in STATE:  # the state as the controller gets it
        blocks.append(_tf([1.0], [1.0] + [0.0] * sense_steps, dt, s, f"{s}_m"))
    dtp = dt * n_pos
    beta = 0.5 ** (1.0 / n_pos)  # acceleration filter: α = 0.5 per position step
    for ax, kp_pos, vp, vi, vd in (
        ("x", g.pos_p, g.vel_p, g.vel_i, g.vel_d),
        ("y", g.pos_p, g.vel_p, g.vel_i, g.vel_d),
        ("z", g.pos_z_p, g.vel_z_p, g.vel_z_i, g.vel_z_d),
    ):
        kp_pos *= on["position"]
        vp, vi, vd = vp * on["velocity"], vi * on["velocity"], vd * on["velocity"]
        blocks += [
            ct.summing_junction([f"{ax}_ref", f"-{ax}_m"], f"ep_{ax}"),
            ct.summing_junction([f"vff_{ax}", f"pv_{ax}"], f"vs_{ax}"),
            _tf([kp_pos], [1.0], dt, f"ep_{ax}", f"pv_{ax}"),
            ct.summing_junction([f"vs_{ax}", f"-v{ax}_m"], f"ev_{ax}"),
            # velocity PI, the integrator updated after use (its 100 Hz steps spread over the 500)
            _tf([vp, vi * dt - vp], [1.0, -1.0], dt, f"ev_{ax}", f"av_{ax}"),
            # D on the measured acceleration: (v[k] − v[k−n])/(n·dt), low-passed
            _tf(
                np.convolve([1.0] + [0.0] * (n_pos - 1) + [-1.0], [vd * (1 - beta) / dtp]),
                np.convolve([1.0] + [0.0] * (n_pos - 1), [1.0, -beta]),
                dt,
                f"v{ax}_m",
                f"dv_{ax}",
            ),
            ct.summing_junction([f"aff_{ax}", f"av_{ax}", f"-dv_{ax}"], f"a_{ax}"),
        ]
    slope = plant.thrust_slope_n
    blocks += [
        _tf([1.0 / G], [1.0], dt, "a_x", "pitch_sp0"),
        _tf([-1.0 / G], [1.0], dt, "a_y", "roll_sp0"),
        _tf([plant.mass_kg / (4.0 * slope)], [1.0], dt, "a_z", "u_collective0"),
        _hold(n_pos, dt, "pitch_sp0", "pitch_sp"),
        _hold(n_pos, dt, "roll_sp0", "roll_sp"),
        _hold(n_pos, dt, "u_collective0", "u_collective"),
        _hold(n_pos, dt, "yaw_ref", "yaw_sp"),
    ]
    ka, kay = g.att_p * on["attitude"], g.att_yaw_p * on["attitude"]
    for ang, rate, k in (("roll", "p", ka), ("pitch", "q", ka), ("yaw", "r", kay)):
        blocks += [
            ct.summing_junction([f"{ang}_sp", f"-{ang}_m"], f"ea_{ang}"),
            _tf([k], [1.0], dt, f"ea_{ang}", f"ra_{ang}"),
        ]
        ff = [f"ra_{ang}", "yaw_rate_ff"] if ang == "yaw" else [f"ra_{ang}"]
        blocks += [
            ct.summing_junction(ff, f"{rate}_sp0"),
            _hold(n_att, dt, f"{rate}_sp0", f"{rate}_sp"),
        ]
    for rate, ch, kp, ki, kd in (
        ("p", "roll", g.rate_p, g.rate_i, g.rate_d),
        ("q", "pitch", g.rate_p, g.rate_i, g.rate_d),
        ("r", "yaw", g.rate_yaw_p, g.rate_yaw_i, g.rate_yaw_d),
    ):
        blocks += [
            ct.summing_junction([f"{rate}_sp", f"-{rate}_m"], f"er_{rate}"),
            _tf([kp, ki * dt - kp], [1.0, -1.0], dt, f"er_{rate}", f"ur_{rate}"),
            _tf([kd / dt, -kd / dt], [1.0, 0.0], dt, f"{rate}_m", f"ud_{rate}"),
            ct.summing_junction([f"ur_{rate}", f"-ud_{rate}"], f"u_{ch}"),
        ]
    blocks.append(
        ct.ss(
            [],
            [],
            [],
            MIXER,
            inputs=[f"u_{c}" for c in CHANNELS],
            outputs=[f"cmd{i}" for i in range(4)],
            name="mixer",
        )
    )
    return blocks


REFERENCES = tuple(
    [f"{a}_ref" for a in "xyz"] + [f"vff_{a}" for a in "xyz"] + [f"aff_{a}" for a in "xyz"]
) + ("yaw_ref", "yaw_rate_ff")


def cascade(
    plant: Plant,
    gains: Gains,
    dt: float = 0.002,
    closed=LOOPS,
    sense_steps: int = SENSE_DELAY_STEPS,
    open_at_esc: bool = True,
    break_at: str | None = None,
):
    """The whole cascade as one system.

    ``open_at_esc``: inputs ESC ``esc0``–``esc3``, outputs the mixer's ``cmd0``–``cmd3`` (the
    loop broken at the plant input: L = −cmd/esc); otherwise the loop is closed, and the system
    maps the references (``REFERENCES``) to the state (``STATE``), or, with ``break_at`` a
    controller signal, that signal (input) to what its block puts out (``<signal>_out``): the
    loop broken there, every other loop closed.
    """
    import control as ct

    blocks = plant_model(plant, dt) + controller_model(plant, gains, dt, closed, sense_steps)
    esc = [f"esc{i}" for i in range(4)]
    cmd = [f"cmd{i}" for i in range(4)]
    kw = dict(check_unused=False, warn_duplicate=False)
    if open_at_esc:
        return ct.interconnect(blocks, inplist=esc, outlist=cmd, inputs=esc, outputs=cmd, **kw)
    wire = ct.ss([], [], [], np.eye(4), inputs=cmd, outputs=esc, name="wire")
    if break_at is not None:
        (src,) = [b for b in blocks if b.output_labels == [break_at]]
        src.set_outputs([f"{break_at}_out"])
        return ct.interconnect(
            [*blocks, wire],
            inplist=[break_at],
            outlist=[f"{break_at}_out"],
            inputs=[break_at],
            outputs=[f"{break_at}_out"],
            **kw,
        )
    return ct.interconnect(
        [*blocks, wire],
        inplist=list(REFERENCES),
        outlist=list(STATE),
        inputs=list(REFERENCES),
        outputs=list(STATE),
        **kw,
    )


# ------------------------------------------------------------------ margins
def frequencies(dt: float, n: int = 3000) -> np.ndarray:
    return np.logspace(-2, math.log10(0.999 * math.pi / dt), n)


def loop_at_esc(plant, gains, dt=0.002, closed=LOOPS, sense_steps=SENSE_DELAY_STEPS, omega=None):
    """(ω, L(e^{jωdt})) of the 4×4 loop broken at the ESC inputs: L = −cmd/esc."""
    omega = frequencies(dt) if omega is None else omega
    sys = cascade(plant, gains, dt, closed, sense_steps)
    H = sys.frequency_response(omega, squeeze=False).complex  # (out, in, ω)
    return omega, -np.moveaxis(H, -1, 0)


def _crossings(y):
    """Indices i where y changes sign between i and i + 1."""
    return np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)


def siso_margins(omega, L) -> Margins:
    """Margins of a SISO loop from its frequency response (every crossover, interpolated)."""
    mag = np.abs(L)
    lm = np.log(np.maximum(mag, 1e-300))
    pm, wc, dm = math.inf, math.nan, math.inf
    for i in _crossings(lm):
        t = lm[i] / (lm[i] - lm[i + 1])
        w = omega[i] + t * (omega[i + 1] - omega[i])
        ph = np.angle(L[i] * (L[i + 1] / L[i]) ** t)  # interpolated along the arc
        m = math.degrees(ph) + 180.0
        m = m - 360.0 if m > 180.0 else m
        if m < pm:
            pm, wc = m, w
        dm = min(dm, max(math.radians(m), 0.0) / w)
    gm_up = gm_down = math.inf
    for i in _crossings(L.imag):
        t = L[i].imag / (L[i].imag - L[i + 1].imag)
        z = L[i] + t * (L[i + 1] - L[i])
        if z.real >= 0:
            continue
        g = -20 * math.log10(abs(z.real))
        if g > 0:
            gm_up = min(gm_up, g)
        else:
            gm_down = min(gm_down, -g)
    S = 1.0 / (1.0 + L)
    alpha = 1.0 / float(np.max(np.abs(S - 0.5)))
    return Margins(gm_up, gm_down, pm, wc, dm, alpha, *_disk_gain_phase(alpha))


def _disk_gain_phase(alpha: float) -> tuple[float, float]:
    """Gain (dB) and phase (°) margins of a balanced disk of size α."""
    if alpha >= 2.0:
        return math.inf, 90.0
    lo, hi = (1 - alpha / 2) / (1 + alpha / 2), (1 + alpha / 2) / (1 - alpha / 2)
    c = (1 + lo * hi) / (lo + hi)
    return 20 * math.log10(hi), math.degrees(math.acos(min(c, 1.0)))


def plant_input_margins(plant, gains, dt=0.002, closed=LOOPS, sense_steps=SENSE_DELAY_STEPS):
    """{channel: Margins} at the mixer input, loop at a time, and "ESC (all four)" for the disk
    margin at the ESC inputs against a full-block perturbation of the four motors together."""
    omega, L = loop_at_esc(plant, gains, dt, closed, sense_steps)
    Lm = np.einsum("ij,wjk,kl->wil", MIXER.T / 4.0, L, MIXER)  # at the mixer input
    eye = np.eye(4)
    Si = np.linalg.inv(eye + Lm)
    out = {}
    for i, ch in enumerate(CHANNELS):
        Li = 1.0 / Si[:, i, i] - 1.0  # channel i open, the others closed
        out[ch] = siso_margins(omega, Li)
    S = np.linalg.inv(eye + L)
    sig = np.linalg.svd(S - 0.5 * eye, compute_uv=False)[:, 0]
    alpha = 1.0 / float(np.max(sig))
    out["ESC (all four)"] = Margins(
        math.nan, math.nan, math.nan, math.nan, math.nan, alpha, *_disk_gain_phase(alpha)
    )
    return out


def margins_at(
    plant, gains, signal: str, dt=0.002, closed=LOOPS, sense_steps=SENSE_DELAY_STEPS
) -> Margins:
    """Margins of the loop broken at a controller ``signal`` (e.g. ``p_sp``), the loops in
    ``closed`` closed."""
    omega = frequencies(dt)
    sys = cascade(plant, gains, dt, closed, sense_steps, open_at_esc=False, break_at=signal)
    return siso_margins(omega, -sys.frequency_response(omega, squeeze=False).complex[0, 0])


def closed_loop_stable(plant, gains, dt=0.002, sense_steps=SENSE_DELAY_STEPS) -> bool:
    sys = cascade(plant, gains, dt, LOOPS, sense_steps, open_at_esc=False)
    return bool(np.max(np.abs(np.linalg.eigvals(sys.A))) < 1.0)


def model_steps(plant: Plant, gains: Gains, dt: float = 0.002) -> dict[str, dict[str, float]]:
    """Overshoot (%) and 2 % settling (s) of the cascade's position steps (the model)."""
    import control as ct

    sys = cascade(plant, gains, dt, open_at_esc=False)
    t = np.arange(0, 10.0, dt)
    out = {}
    for name, ref, y in (("position xy", "x_ref", "x"), ("position z", "z_ref", "z")):
        r = ct.step_response(sys, t, input=REFERENCES.index(ref), output=STATE.index(y))
        out[name] = step_figures(t, np.asarray(r.outputs).ravel(), 1.0)
    return out


def step_figures(t, y, final) -> dict[str, float]:
    """Overshoot (%) and 2 % settling time (s) of a step response ``y(t)`` towards ``final``."""
    over = max(0.0, (float(np.max(y)) - final) / final * 100)
    outside = np.flatnonzero(np.abs(y - final) > 0.02 * abs(final))
    settle = (
        float(t[outside[-1] + 1])
        if outside.size and outside[-1] + 1 < len(t)
        else (float(t[0]) if not outside.size else math.inf)
    )
    return {"overshoot_pct": over, "settling_s": settle}

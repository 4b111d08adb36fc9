"""The cascade's inner loops inside JSBSim's flight control system.

``fcs_system(controller)`` writes a JSBSim ``<system>`` (XML) that computes, inside
``FGFDMExec::Run``, what ``flightsim.controller.Controller`` computes in Python on every physics
step: the body-rate PID with derivative on the measurement and anti-windup, the mixer with
attitude before thrust, and on the attitude loop's steps (every ``att_every``-th) the attitude P
with its Euler kinematics. The loops above (position and velocity, 100 Hz) stay in Python and
write their setpoints into properties once a tick: the attitude setpoint, the collective
throttle, the yaw-rate feed-forward. ``model_with_fcs`` writes the vehicle's aircraft folder,
the system inserted, into a cache folder, and ``FcsLink`` binds the properties through cached
property nodes.

The same discrete controller, step for step. In the Python loop the command of step k is
computed from the state read after physics step k − 1 and written before step k. Inside JSBSim
the state after step k − 1 is gone once step k's integration has run, so the system keeps a copy
(``fcs/psoba/cur-*``, its channel ``save``, the last one) and the rate loop of step k reads that
copy (and, for the derivative, the copy before it, ``prev-*``); its commands are written to
``fcs/cmd{FR,AL,FL,AR}_ext_nd`` before the model's own flight control reads them in the same
step, exactly when Python's ``set_motors`` would have. Every expression is written in the order
of the Python code's arithmetic, each operation a double operation, so the two loops agree to the
last bit where the libm functions do (``tests/test_fcs.py`` compares them).

Rates. The rate loop and the mixer run every step. The attitude loop's channel runs on the steps
where ``fcs/psoba/k`` (the flight's step, set to 0 at its start) is a multiple of ``att_every``,
as ``Controller.step`` runs it: a channel ``execute`` flag from a step counter rather than
JSBSim's ``execrate``, whose phase is set by the frames run since the last reset (the reset's
spin-up included) and cannot be set.

With sensors (``gyro_sigma``): the gyro's sample of each step (the body rates at its start, white
noise drawn by JSBSim's generator, ``<random>``) and the specific force are summed into the delta
angle and velocity (``da-*``, ``dv-*``) that ``flightsim.nav`` reads once a filter tick; the rate
loop flies on the sample plus the gyro bias's error (``gbe-*``), the attitude loop on the truth
plus the estimate's error (``err-*``), both written by the navigation on each filter tick.
JSBSim draws with C++'s ``std::normal_distribution``, whose sequence differs between standard
libraries: the same seed gives the same flight on one platform (``FlightConfig(fcs=False)`` for
the same bits everywhere).

Diagnostics: the motor saturation of each step (``fcs/psoba/sat``, what holds the integrators on
the next step) and its count over the flight (``sat-steps``); the integrators are held while
``fcs/psoba/hold`` is set (the vehicle on its gear). The motors' electrical power after each step
is summed (``power-sum``, before the ESCs move in the next step: ``Quadcopter.motor_power_w``
after a step) for the pack, drawn once a tick.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import re
import shutil
import tempfile
from pathlib import Path

from psoba.errors import InputError

P = "fcs/psoba/"
MOTORS = ("FR", "AL", "FL", "AR")
# the mixer (controller.py): each motor's signs of the roll, pitch and yaw torques
MIX = ((-1, -1, -1), (1, 1, -1), (1, -1, 1), (-1, 1, 1))
INPUTS = (
    "engage", "hold", "ratio", "roll-sp", "pitch-sp", "yaw-sp", "yaw-rate-ff", "u0",
    "err-roll", "err-pitch", "err-yaw", "gbe-p", "gbe-q", "gbe-r",
)  # fmt: skip
STATES = (
    "k", "att-due", "sat", "sat-steps", "power-sum",
    "cur-p", "cur-q", "cur-r", "prev-p", "prev-q", "prev-r", "cur-roll", "cur-pitch", "cur-yaw",
    "ir-p", "ir-q", "ir-r", "p-sp", "q-sp", "r-sp", "t-p", "t-q", "t-r",
    "m-FR", "m-AL", "m-FL", "m-AR", "top", "bottom", "scale", "u0-mix", "e-roll", "e-pitch",
    "dpsi", "w-p", "w-q", "w-r", "in-p", "in-q", "in-r", "in-prev-p", "in-prev-q", "in-prev-r",
    "da-x", "da-y", "da-z", "dv-x", "dv-y", "dv-z",
)  # fmt: skip


def _v(x: float) -> str:
    return f"<v>{float(x)!r}</v>"


def _p(name: str) -> str:
    return f"<p>{name if '/' in name else P + name}</p>"


def _op(op: str, *args: str) -> str:
    return f"<{op}>{''.join(args)}</{op}>"


def _fn(name: str, expr: str, clip: tuple[float, float] | None = None) -> str:
    c = f"<clipto><min>{-clip[1]!r}</min><max>{clip[1]!r}</max></clipto>" if clip else ""
    return (
        f'<fcs_function name="{P}{name}-fn"><function>{expr}</function>{c}'
        f"<output>{P}{name}</output></fcs_function>"
    )


def _copy(src: str, dst: str, gain: float = 1.0) -> str:
    return (
        f'<pure_gain name="{P}{dst}-copy"><input>{src}</input><gain>{gain!r}</gain>'
        f"<output>{P}{dst}</output></pure_gain>"
    )


def _wrap(e: str) -> str:
    """e wrapped to (−π, π] as the controller does: atan2(sin e, cos e), only when out of it."""
    inside = _op("and", _op("gt", e, _v(-math.pi)), _op("le", e, _v(math.pi)))
    return _op("ifthen", inside, e, _op("atan2", _op("sin", e), _op("cos", e)))


def esc_outputs(root: str, model: str) -> list[str]:
    """The properties of the components that write ``fcs/throttle-pos-norm[i]`` in the model's
    files, i = 0…3: what the ESCs gave in the last step (JSBSim sets ``throttle-pos-norm`` to the
    throttle command at the start of each step's flight control)."""
    names = {}
    for f in sorted((Path(root) / "aircraft" / model).glob("*.xml")):
        text = f.read_text(encoding="utf-8", errors="replace")
        for m in re.finditer(
            r'<(\w+)\s+name="([^"]+)"\s*>(?:(?!name=").)*?<output>\s*fcs/throttle-pos-norm\[(\d)\]',
            text,
            re.S,
        ):
            name = m.group(2).strip()
            names[int(m.group(3))] = (
                name if "/" in name else "fcs/" + re.sub(r"[^a-z0-9_.\-]", "-", name.lower())
            )
    return [names[i] for i in range(4)]


def fcs_system(
    controller,
    motor_volts: float = 1.0,
    escs: list[str] | None = None,
    gyro_sigma: float | None = None,
) -> str:
    """The ``<system>`` of ``controller``'s inner loops (a ``flightsim.controller.Controller``)
    for a vehicle whose motors were modelled at ``motor_volts`` (the power's scale) and whose
    ESCs' outputs are ``escs`` (:func:`esc_outputs`); ``gyro_sigma``: the loops fly on an IMU
    whose gyro has this white noise per step (rad/s), and the estimate's errors (below)."""
    escs = escs or [f"fcs/throttle-pos-norm[{i}]" for i in range(4)]
    imu = gyro_sigma is not None
    rin, rprev = ("in", "in-prev") if imu else ("cur", "prev")
    g, lim, dt = controller.gains, controller.limits, controller.dt
    n_att = controller.att_every
    props = "".join(
        f'<property value="{1.0 if n == "ratio" else 0.0}">{P}{n}</property>'
        for n in INPUTS + STATES
    )
    # the motors' power after the last step (before the ESCs move): the pack's draw
    watts = []
    for i in range(4):
        w = _op("product", _p(escs[i]),
                _p(f"propulsion/engine[{i}]/current-amperes"))  # fmt: skip
        watts.append(_op("max", w, _v(0.0)))
    power = _op("sum", _op("sum", watts[0], watts[1]), _op("sum", watts[2], watts[3]))
    power = _op("product", power, _v(motor_volts))
    power_ch = _fn("power-sum", _op("sum", _p("power-sum"), power))
    # the IMU: the rate loop's input, the gyro's last sample less the bias estimate (the bias's
    # error from Python), and the specific force over the last step (JSBSim's forces, computed
    # after the flight control) summed for the filter; the gyro's samples below, in ``save``
    sense = []
    if imu:
        for a in "pqr":
            sense.append(
                f'<summer name="{P}in-{a}-sum"><input>{P}w-{a}</input><input>{P}gbe-{a}</input>'
                f"<output>{P}in-{a}</output></summer>"
            )
        per_mass = _op("quotient", _v(0.3048), _p("inertia/mass-slugs"))
        for x, sign in (("x", 1.0), ("y", -1.0), ("z", -1.0)):
            f = _op("product", _v(sign), _p(f"forces/fb{x}-total-lbs"), per_mass)
            sense.append(_fn(f"dv-{x}", _op("sum", _p(f"dv-{x}"), _op("product", f, _v(dt)))))
    # attitude P: Euler-rate setpoints from the wrapped errors, the ZYX kinematics to body rates
    # (with an IMU on the estimate: the truth and the estimate's error, held over a filter tick)
    att_in = {
        a: _op("sum", _p(f"cur-{a}"), _p(f"err-{a}")) if imu else _p(f"cur-{a}")
        for a in ("roll", "pitch", "yaw")
    }
    e = {a: _op("difference", _p(f"{a}-sp"), att_in[a]) for a in ("roll", "pitch", "yaw")}
    ym, rm = lim.yaw_rate_max_rad_s, lim.rate_max_rad_s
    dpsi = _op("sum", _op("product", _v(g.att_yaw_p), _wrap(e["yaw"])), _p("yaw-rate-ff"))
    sphi, cphi = _op("sin", att_in["roll"]), _op("cos", att_in["roll"])
    sth, cth = _op("sin", att_in["pitch"]), _op("cos", att_in["pitch"])
    att = [
        _fn("e-roll", _wrap(e["roll"])),
        _fn("e-pitch", _wrap(e["pitch"])),
        _fn("dpsi", dpsi, (-ym, ym)),
    ]
    dphi = _op("product", _v(g.att_p), _p("e-roll"))
    dth = _op("product", _v(g.att_p), _p("e-pitch"))
    att += [
        _fn("p-sp", _op("difference", dphi, _op("product", sth, _p("dpsi"))), (-rm, rm)),
        _fn(
            "q-sp",
            _op("sum", _op("product", cphi, dth), _op("product", sphi, cth, _p("dpsi"))),
            (-rm, rm),
        ),
        _fn(
            "r-sp",
            _op(
                "sum",
                _op("product", _v(-1.0), sphi, dth),
                _op("product", cphi, cth, _p("dpsi")),
            ),
            (-ym, ym),
        ),
    ]
    # body-rate PID, derivative on the measurement; the integrators after the torques
    rate = []
    axes = (("p", g.rate_p, g.rate_i, g.rate_d), ("q", g.rate_p, g.rate_i, g.rate_d),
            ("r", g.rate_yaw_p, g.rate_yaw_i, g.rate_yaw_d))  # fmt: skip
    for a, kp, _, kd in axes:
        err = _op("difference", _p(f"{a}-sp"), _p(f"{rin}-{a}"))
        t = _op("sum", _op("product", _v(kp), err), _p(f"ir-{a}"))
        if kd:
            d = _op("difference", _p(f"{rin}-{a}"), _p(f"{rprev}-{a}"))
            t = _op("difference", t, _op("quotient", _op("product", _v(kd), d), _v(dt)))
        ya = lim.yaw_authority
        rate.append(_fn(f"t-{a}", t, (-ya, ya) if a == "r" else None))
    held = _op("or", _p("sat"), _p("hold"))
    m = lim.rate_i_max
    for a, _, ki, _ in axes:
        err = _op("difference", _p(f"{a}-sp"), _p(f"{rin}-{a}"))
        step = _op("sum", _p(f"ir-{a}"), _op("product", _v(ki), err, _v(dt)))
        rate.append(_fn(f"ir-{a}", _op("ifthen", held, _p(f"ir-{a}"), step), (-m, m)))
    # the mixer: saturation keeps the attitude first (a summer adds from 0.0 in order, as
    # Python's -tr - tp - ty does)
    for name, signs in zip(MOTORS, MIX, strict=True):
        ins = "".join(
            f"<input>{'' if sg > 0 else '-'}{P}t-{a}</input>"
            for sg, a in zip(signs, "pqr", strict=True)
        )
        rate.append(f'<summer name="{P}m-{name}-sum">{ins}<output>{P}m-{name}</output></summer>')
    ms = [_p(f"m-{n}") for n in MOTORS]
    rate.append(_fn("top", _op("max", *ms)))
    rate.append(_fn("bottom", _op("min", *ms)))
    lo = lim.idle_throttle
    span = 1.0 - lo
    spread = _op("difference", _p("top"), _p("bottom"))
    rate.append(_fn("scale", _op("ifthen", _op("gt", spread, _v(span)),
                                 _op("quotient", _v(span), spread), _v(1.0))))  # fmt: skip
    top = _op("product", _p("top"), _p("scale"))
    bottom = _op("product", _p("bottom"), _p("scale"))
    high = _op("gt", _op("sum", _p("u0"), top), _v(1.0))
    low = _op("lt", _op("sum", _p("u0"), bottom), _v(lo))
    keep = _op("ifthen", low, _op("difference", _v(lo), bottom), _p("u0"))
    rate.append(_fn("u0-mix", _op("ifthen", high, _op("difference", _v(1.0), top), keep)))
    rate.append(_fn("sat", _op("or", _op("gt", spread, _v(span)), high, low)))
    rate.append(
        f'<summer name="{P}sat-count"><input>{P}sat-steps</input><input>{P}sat</input>'
        f"<output>{P}sat-steps</output></summer>"
    )
    for name in MOTORS:  # the ESC inputs, scaled by the pack's sag
        u = _op("sum", _p("u0-mix"), _op("product", _p(f"m-{name}"), _p("scale")))
        rate.append(_fn(f"ext-{name}", _op("product", u, _p("ratio"))))
        rate[-1] = rate[-1].replace(f"<output>{P}ext-{name}</output>",
                                    f"<output>fcs/cmd{name}_ext_nd</output>")  # fmt: skip
    # the state after this step, for the next step's loops (FRD → FLU, NED → ENU); the
    # attitude only before the attitude loop's steps
    save = [_copy(P + f"{rin}-{a}", f"{rprev}-{a}") for a, _, _, kd in axes if kd]
    if imu:  # the rates at the start of the step just run, the gyro's sample of them
        save += [_copy(P + f"cur-{a}", f"prev-{a}") for a in "pqr"]
    save += [
        _copy("velocities/p-rad_sec", "cur-p"),
        _copy("velocities/q-rad_sec", "cur-q", -1.0),
        _copy("velocities/r-rad_sec", "cur-r", -1.0),
    ]
    if n_att == 2:  # every other step: a toggle
        save.append(
            f'<summer name="{P}toggle"><input>-{P}att-due</input><bias>1.0</bias>'
            f"<output>{P}att-due</output></summer>"
        )
    elif n_att > 2:  # the step counter, the next step's due flag
        save.append(
            f'<summer name="{P}step"><input>{P}k</input><bias>1.0</bias><output>{P}k</output>'
            "</summer>"
        )
        save.append(_fn("att-due", _op("eq", _op("mod", _p("k"), _v(n_att)), _v(0.0))))
    if imu:  # the gyro's sample of the step just run: the rates at its start, white noise
        for a, x in zip("pqr", "xyz", strict=True):
            w = _op("sum", _p(f"prev-{a}"), f'<random stddev="{gyro_sigma!r}"/>')
            save.append(_fn(f"w-{a}", w))
            da = _op("sum", _p(f"da-{x}"), _op("product", _p(f"w-{a}"), _v(dt)))
            save.append(_fn(f"da-{x}", da))
    yaw = _op("difference", _v(1.5707963267948966), _p("attitude/psi-rad"))
    save_att = [
        _copy("attitude/phi-rad", "cur-roll"),
        _copy("attitude/theta-rad", "cur-pitch", -1.0),
        _fn("cur-yaw", _op("atan2", _op("sin", yaw), _op("cos", yaw))),
    ]
    on = f'execute="{P}engage"'
    return (
        f'<system name="psoba cascade inner loops">{props}'
        f'<channel name="psoba power" {on}>{power_ch}{"".join(sense)}</channel>'
        f'<channel name="psoba attitude" execute="{P}att-due">{"".join(att)}</channel>'
        f'<channel name="psoba rates and mixer" {on}>{"".join(rate)}</channel>'
        f'<channel name="psoba save" {on}>{"".join(save)}</channel>'
        f'<channel name="psoba save attitude" execute="{P}att-due">{"".join(save_att)}</channel>'
        "</system>"
    )


def model_with_fcs(root: str, model: str, system: str) -> tuple[str, str]:
    """The aircraft folder of ``model`` (under ``root``/aircraft) with ``system`` inserted
    before its first system (or flight control, or at its end), written once into a cache folder
    named by the hash of the folder's files, the system and JSBSim's version (a folder missing a
    file is written again); returns (aircraft path, model name) for ``load_model_with_paths``.
    InputError (one line) when the temporary folder cannot be written."""
    import jsbsim

    src = Path(root) / "aircraft" / model
    text = (src / f"{model}.xml").read_text(encoding="utf-8")
    marks = [i for i in (text.find("<system"), text.find("<flight_control")) if i >= 0]
    at = min(marks) if marks else text.rindex("</fdm_config>")
    patched = text[:at] + system + "\n" + text[at:]
    files = sorted(f for f in src.rglob("*") if f.is_file())
    digest = hashlib.sha256(f"{jsbsim.__version__}\0{patched}".encode())
    for f in files:
        digest.update(f"\0{f.relative_to(src).as_posix()}\0".encode())
        digest.update(f.read_bytes())
    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    base = Path(tempfile.gettempdir()) / f"psoba-flight-fcs-{user}" / digest.hexdigest()[:16]
    if all((base / model / f.relative_to(src)).is_file() for f in files):
        return str(base), model
    try:
        base.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(dir=base.parent))
        try:
            shutil.copytree(src, work / model)
            (work / model / f"{model}.xml").write_text(patched, encoding="utf-8")
            if base.exists():  # a folder left incomplete: replaced whole
                shutil.rmtree(base, ignore_errors=True)
            with contextlib.suppress(OSError):  # another process wrote it first: the same
                os.replace(work, base)
        finally:
            shutil.rmtree(work, ignore_errors=True)
    except OSError as exc:
        raise InputError(
            f"cannot write the vehicle's model with its flight control system under "
            f"{base.parent} ({exc.strerror or exc}); set TMPDIR to a writable folder"
        ) from None
    return str(base), model


class FcsLink:
    """The system's properties on one JSBSim instance, through cached property nodes."""

    engaged = False

    def __init__(self, fdm) -> None:
        self.fdm = fdm
        pm = fdm.get_property_manager()
        self.nodes = {n: pm.get_node(P + n, False) for n in INPUTS + STATES}
        nd = self.nodes
        self.set_att = (nd["roll-sp"].set_double_value, nd["pitch-sp"].set_double_value,
                        nd["yaw-sp"].set_double_value)  # fmt: skip
        self.set_u0 = nd["u0"].set_double_value
        self.set_ff = nd["yaw-rate-ff"].set_double_value
        self.set_ratio = nd["ratio"].set_double_value
        self.get_mix = [nd[n].get_double_value for n in ("u0-mix", "scale")] + [
            nd[f"m-{m}"].get_double_value for m in MOTORS
        ]
        self.get_rate_sp = [nd[f"{a}-sp"].get_double_value for a in "pqr"]
        self.get_sat = nd["sat"].get_double_value
        self.get_sat_steps = nd["sat-steps"].get_double_value
        self.get_power = nd["power-sum"].get_double_value
        self.set_power = nd["power-sum"].set_double_value
        self._deltas = [nd[f"d{q}-{x}"] for q in "av" for x in "xyz"]
        self._errors = [
            nd[n].set_double_value
            for n in ("err-roll", "err-pitch", "err-yaw", "gbe-p", "gbe-q", "gbe-r")
        ]

    def seed_noise(self, seed: int) -> None:
        """Seed JSBSim's generator, the gyro's white noise (``simulation/randomseed``)."""
        self.fdm["simulation/randomseed"] = int(seed) % (2**31 - 1)

    def imu_deltas(self, dv_next) -> list[float]:
        """The delta angle (FLU, rad: the gyro's samples up to the last step's, white noise in,
        no bias) and delta velocity (m/s: the specific force's up to the step before) summed
        since the last call; the sums start again, the delta velocity from ``-dv_next``, the
        last step's, which the caller adds itself and the system adds at the next step."""
        out = []
        for i, node in enumerate(self._deltas):
            out.append(node.get_double_value())
            node.set_double_value(0.0 if i < 3 else -dv_next[i - 3])
        return out

    def set_errors(self, roll, pitch, yaw, gp, gq, gr) -> None:
        """The estimate's attitude less the truth (Euler angles, rad) and the gyro bias less its
        estimate (FLU, rad/s): what the inner loops fly on until the next filter tick."""
        a, b, c, d, e, f = self._errors
        a(roll)
        b(pitch)
        c(yaw)
        d(gp)
        e(gq)
        f(gr)

    def start(self, controller, s, hold: bool, ratio: float) -> None:
        """Engage the loops at a flight's start, their state the controller's after ``reset``
        and the vehicle's state ``s`` (a ``flightsim.vehicle.State``) as the last one read."""
        set_ = {n: node.set_double_value for n, node in self.nodes.items()}
        for n in STATES:
            set_[n](0.0)
        for a in "pqr":
            set_[f"cur-{a}"](getattr(s, a))
            set_[f"prev-{a}"](getattr(s, a))
        for a in ("roll", "pitch", "yaw"):
            set_[f"cur-{a}"](getattr(s, a))
        for a in "pqr":  # the rate loop's input before the first sample: the truth
            set_[f"w-{a}"](getattr(s, a))
            set_[f"in-prev-{a}"](getattr(s, a))
        for n in ("err-roll", "err-pitch", "err-yaw", "gbe-p", "gbe-q", "gbe-r"):
            set_[n](0.0)
        set_["att-due"](1.0)
        set_["hold"](1.0 if hold else 0.0)
        set_["ratio"](ratio)
        set_["u0"](controller.u0)
        set_["engage"](1.0)
        self.engaged = True

    def stop(self) -> None:
        self.engaged = False
        self.nodes["engage"].set_double_value(0.0)
        self.nodes["att-due"].set_double_value(0.0)

    def setpoints(self, controller, yaw_rate_ff: float) -> None:
        """The position loop's outputs (``Controller.outer``): attitude setpoint, collective."""
        r, p, y = controller.att_sp
        a, b, c = self.set_att
        a(r)
        b(p)
        c(y)
        self.set_u0(controller.u0)
        self.set_ff(yaw_rate_ff)

    def hold(self, on: bool) -> None:
        self.nodes["hold"].set_double_value(1.0 if on else 0.0)

    def commands(self) -> tuple[float, float, float, float]:
        """The ESC inputs of the last step, before the pack's sag (what ``Controller.step``
        returns)."""
        u0, k, a, b, c, d = self.get_mix
        u, s = u0(), k()
        return u + a() * s, u + b() * s, u + c() * s, u + d() * s

    def diagnostics(self, d) -> None:
        """The inner loops' part of ``d`` (``Diagnostics``): the body-rate setpoints and the
        motor saturation of the last step."""
        p, q, r = self.get_rate_sp
        d.p_sp, d.q_sp, d.r_sp = p(), q(), r()
        d.motor_saturated = self.get_sat() != 0.0

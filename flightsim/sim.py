"""fly(): a timed reference flown by a vehicle under a controller, over a scene's terrain.

    log = fly(vehicle, controller, reference, scene, wind, seed=1)
    log = fly_scene(scene, reference, wind, seed=1)   # the scene's vehicle in JSBSim under the cascade

The vehicle and the controller are parts passed in (``flightsim.parts``: their protocols and the
defaults); the loop around them is here: the reference point of each step, the wind and gusts,
the terrain under the vehicle, the exit tests (``flightsim.exits``: a touchdown, a crash into
the terrain or a building, tested every physics step on the vehicle's footprint; a loss of
control or a fall; the pack run empty; a divergence to NaN; the goal; the time allowed), the
sensors and the navigation filter the controller flies on (``flightsim.sensors``,
``flightsim.nav``; profile ``ideal``: the true state) and the log (``flightsim.log``). A
diverging simulation ends with its status, never with an exception.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from psoba.errors import InputError, require_numbers
from psoba.geometry import box_table, first_box_hit, first_prism_hit, prism_table
from psoba.scene import Scene, Wind
from psoba.scene_ranges import ON_GROUND_M
from psoba.scene_wind import wind_in_grid

from .exits import (
    CHECK_HZ,
    ExitStatus,
    Falling,
    LossOfControl,
    TerrainContact,
    battery_empty,
    battery_figures,
    diverged,
    goal_reached,
    hit_building,
    hit_prism,
    landed_where_meant,
    no_battery,
    timed_out,
    timeout_s,
    took_off,
)
from .ground import Ground
from .log import FlightLog, LogBuffer
from .nav import Navigator
from .nav_log import UncertaintyLog
from .parts import FlightController, Vehicle, default_controller, make_vehicle, spin_up
from .sensors import SensorProfile, sensor_profile
from .trajectory import Reference
from .vehicle import State

__all__ = ["ExitStatus", "FlightConfig", "FlightLog", "fly", "fly_scene"]

START_ON_GROUND_M = ON_GROUND_M  # a reference starting lower above the terrain starts on the legs
START_BELOW_TOLERANCE_M = 1e-6  # a start this little below the terrain is rounding, not an error
LIFT_OFF_M = 0.05  # a vehicle started on its gear has lifted off once its CG is this much higher
START_BLEND_S = 5.0  # with sensors: the reference is moved from the estimate's start over this
REACH_M = 0.5  # a tick runs whole only this far (and its motion's) from the terrain and buildings


@dataclass(frozen=True)
class FlightConfig:
    """How a flight is run (the step is the vehicle's: ``flightsim.parts.make_vehicle``).

    Attributes:
        log_hz: frequency of the logged arrays (1 Hz to the vehicle's rate; with sensors a
            divisor of the filter's 100 Hz, its ticks).
        goal_tolerance_m: how close to the goal the vehicle must settle to complete.
        settle_s: time allowed past the reference's end to settle at the goal (then within
            tolerance it counts as completed anyway).
        timeout_s: simulated time allowed; None: 1.5 × the reference's duration + 30 s.
        fcs: the cascade's inner loops inside JSBSim (``flightsim.fcs``) where the controller
            and vehicle can (the cascade, a ``Quadcopter`` without ESC delay); False: in Python.
            On sensors the gyro's noise is then JSBSim's (C++ ``<random>``): the same seed gives
            the same flight on one platform; False for the same bits on every platform.
    """

    log_hz: float = 50.0
    goal_tolerance_m: float = 2.0
    settle_s: float = 3.0
    timeout_s: float | None = None
    fcs: bool = True

    def __post_init__(self) -> None:
        require_numbers(self, ["log_hz", "goal_tolerance_m"], positive=True, label="flight")
        require_numbers(self, ["settle_s"], label="flight")
        if self.timeout_s is not None:
            require_numbers(self, ["timeout_s"], positive=True, label="flight")
        if self.log_hz < 1:
            raise InputError(f"log rate {self.log_hz!r} Hz must be from 1 Hz to the flight's rate")


def _seed(seed) -> int:
    """``seed`` as an int; InputError unless a whole number ≥ 0 (NumPy integers too, not bools)."""
    value = int(seed) if isinstance(seed, np.integer) else seed
    require_numbers(SimpleNamespace(seed=value), ["seed"], label="flight")
    if not isinstance(value, int):
        raise InputError(f"flight seed = {seed!r} must be a whole number ≥ 0")
    return value


def fly(
    vehicle: Vehicle,
    controller: FlightController,
    reference: Reference,
    scene: Scene,
    wind: Wind | None = None,
    seed: int = 0,
    config: FlightConfig | None = None,
    progress=None,
    *,
    sensors: SensorProfile | str | None = None,
    sensor_seed: int | None = None,
) -> FlightLog:
    """Fly ``reference`` with ``vehicle`` under ``controller`` in ``scene`` (terrain, buildings)
    and ``wind`` (default: the scene's; true axes, turned into the grid's: ``wind_in_grid``).

    The vehicle is reset to the reference's start (on its legs if the start is on the ground,
    else in a hover) and the controller is reset: both may be reused from flight to flight. A
    reference starting on the ground is rebuilt to start where the vehicle stands, its centre of
    gravity ``vehicle.gear_m`` up (``Reference.starting_at``), and the controller's integrators
    are held (``hold_integrators``, where it has one) until the vehicle has lifted off its gear.
    The controller acts on the state read after the previous physics step.
    Args:
        seed: seeds the vehicle's random processes (the turbulence); recorded in the log.
        progress: optional callable(sim_time_s, total_s) called about once a simulated second.
        sensors: a :class:`flightsim.sensors.SensorProfile` or a profile's name; None or
            ``"ideal"``: the controller acts on the true state, else on the navigation filter's
            estimate from the profile's sensors (``flightsim.nav``).
        sensor_seed: seeds the sensors' noise (default: ``seed``).
    """
    config = config or FlightConfig()
    wind = wind_in_grid(scene.wind if wind is None else wind, scene.terrain)
    seed = _seed(seed)
    profile = sensor_profile("ideal" if sensors is None else sensors)
    sensor_seed = seed if sensor_seed is None else _seed(sensor_seed)
    dt = vehicle.dt
    if controller.dt != dt:
        raise InputError(
            f"the controller steps every {controller.dt!r} s but the vehicle every {dt!r} s; "
            "build the controller for the vehicle's step (flightsim.parts.default_controller)"
        )
    rate_hz = 1.0 / dt
    if config.log_hz > rate_hz:
        raise InputError(
            f"log rate {config.log_hz!r} Hz must be from 1 Hz to the simulation rate ({rate_hz:g} Hz)"
        )
    t_wall = time.perf_counter()
    ground = Ground(scene.terrain)
    x0, y0, z0 = reference.pos[0].tolist()
    h0 = ground(x0, y0)
    if z0 < h0 - START_BELOW_TOLERANCE_M:
        raise InputError(
            f"the reference starts {h0 - z0:.2f} m below the terrain at ({x0:.1f}, {y0:.1f}); start above the ground"
        )
    on_ground = z0 - h0 < START_ON_GROUND_M
    if on_ground:  # the reference starts where the vehicle stands: its CG on the gear
        reference = reference.starting_at(h0 + vehicle.gear_m)
    points, hold = reference.points(), reference.hold()
    (x0, y0, z0), yaw0 = points[0].pos, points[0].yaw
    controller.reset()
    # on the ground, the integrators are held until the vehicle has lifted off its gear
    holding = on_ground and hasattr(controller, "hold_integrators")
    if holding:
        controller.hold_integrators = True
    lift_off_m = vehicle.gear_m + LIFT_OFF_M
    use_fcs, system = getattr(vehicle, "use_fcs", None), None
    if config.fcs and use_fcs is not None and hasattr(controller, "fcs_system"):
        imu = None if profile.ideal else profile.imu  # the gyro's white noise per step:
        sigma = None if imu is None else imu.gyro_noise_rad_s_rthz / math.sqrt(dt)
        if not vehicle.esc_delay_steps:
            system = controller.fcs_system(vehicle.motor_volts, vehicle.esc_outputs, sigma)
    if use_fcs is not None:  # the inner loops inside JSBSim, or the model alone
        use_fcs(system)
    if on_ground:
        vehicle.reset(x0, y0, h0 + vehicle.gear_m, yaw0, h0, 0.0, seed)
    else:
        vehicle.reset(x0, y0, z0, yaw0, h0, spin_up(controller, z0), seed)
    vehicle.set_wind(wind.steady_mps)
    vehicle.set_turbulence(wind.turbulence, wind.turbulence_wind_mps)
    gusts = sorted(wind.gusts, key=lambda g: g.start_s)

    ref_dt, n_ref, t_end_ref = reference.dt_s, len(points), reference.duration_s
    timeout = timeout_s(t_end_ref, config)
    n_steps = math.ceil(timeout / dt)
    log_every = max(1, round(rate_hz / config.log_hz))
    nav = None if profile.ideal else Navigator(profile, vehicle, sensor_seed)
    log = LogBuffer(n_steps // log_every + 2, nav is not None)  # every logged step, and a crash's
    nlog = None if nav is None else UncertaintyLog(nav, log, log_every)  # 1σ, NEES in batches
    goal, buildings = points[-1].pos, scene.buildings
    boxes = box_table(buildings)
    margin = vehicle.footprint.rotor_radius_m  # buildings are kept a rotor radius away
    footprints, prisms = prism_table(scene.building_prisms), scene.building_prisms.prisms
    roofs = [b[4] for b in boxes] + [f[5] for f in footprints]
    top = max(roofs, default=-math.inf) + margin  # above: no building
    contact = TerrainContact(scene.terrain, vehicle.footprint, goal, config.goal_tolerance_m)
    lost_control, falling = LossOfControl(), Falling()
    check_every = max(1, round(rate_hz / CHECK_HZ))
    airborne = not on_ground
    exit_ = None
    sat_steps = tilt_steps = 0
    next_progress = 1.0
    state = vehicle.state()
    fcs = vehicle.fcs if system is not None else None
    if fcs is not None:
        fcs.start(controller, state, holding, vehicle.pack_ratio)
    shift = None  # with sensors: where the vehicle believes it starts, less the reference's start
    lifted = not on_ground
    lift_t = 0.0
    if nav is not None:
        nav.start(state, z0)  # the mission's start height: the vehicle's home
        ex, ey, ez = nav.position()
        shift = (ex - x0, ey - y0, ez - z0)
        if fcs is not None:
            nav.attach(fcs, state)
    battery = getattr(vehicle, "battery", None)
    weather = getattr(vehicle, "update_weather", None)
    weather_every = getattr(vehicle, "weather_every", 10)
    battery_state = vehicle.battery_state if battery is not None else no_battery
    # Ticks: away from the terrain and the buildings a tick of ``tick`` physics steps (the
    # position rate) at once: everything runs on its first step, its later steps only the inner
    # loops (in JSBSim with ``fcs``); near a contact every step is a tick.
    tick = _tick_steps(vehicle, controller, nav, log_every, check_every)
    read_rates, read_attitude = (getattr(vehicle, n, None) for n in ("read_rates", "read_attitude"))
    att_every = getattr(controller, "att_every", 1)
    power = vehicle.motor_power_w if tick > 1 and battery is not None else None
    s_in = State(*([0.0] * 12)) if tick > 1 else None  # the truth on a tick's later steps
    est_in = State(*([0.0] * 12)) if tick > 1 else None  # the estimate on them
    reach_m = REACH_M + tick * dt * 20.0  # 20 m/s: beyond any vehicle's speed over one tick
    run = vehicle.fdm.run if tick > 1 else None
    k = 0
    while k < n_steps:
        t = k * dt
        i = int(t / ref_dt)
        point = points[i] if i < n_ref else hold
        while gusts and gusts[0].start_s <= t:
            gu = gusts.pop(0)
            vehicle.cosine_gust(gu.rise_s, gu.hold_s, gu.magnitude_mps, *gu.direction)
        exit_ = diverged(t, state)  # before anything reads the state
        if exit_ is not None:
            break
        h = ground(state.x, state.y)
        clear = state.z - h
        if weather is not None and k % weather_every == 0:
            weather(clear, state)  # the wind at this height above ground, turbulence
        if not lifted and clear > lift_off_m:
            lifted, lift_t = True, t
            if holding:
                holding = controller.hold_integrators = False
                if fcs is not None:
                    fcs.hold(False)
        # The controller acts on the state now (read after the last step), or on the estimate
        if nav is None:
            estimate, target = state, point
        else:
            if fcs is None or k % nav.every == 0:  # with fcs: on filter ticks
                estimate = nav.step(state)
            target = point
            if shift is not None:  # take off from where the vehicle believes it stands
                target, shift = _shifted(
                    point, shift, 1.0 if not lifted else 1.0 - (t - lift_t) / START_BLEND_S
                )
        d = controller.diagnostics
        if fcs is None:
            u = controller.step(estimate, target)
            vehicle.set_motors(u)
            sat_steps += d.motor_saturated
        else:  # the position loop here, the inner loops in JSBSim's run
            if k % controller.pos_every == 0:
                controller.outer(estimate, target)
                fcs.setpoints(controller, target.yaw_rate)
            else:
                fcs.set_ff(target.yaw_rate)
        tilt_steps += d.tilt_limited
        vehicle.set_terrain(h)
        n = (
            tick
            if tick > 1
            and k % tick == 0
            and k + tick <= n_steps
            and airborne
            and clear > contact.near_m + reach_m
            and not (
                state.z <= top + reach_m
                and (
                    first_box_hit(boxes, state.x, state.y, state.z, margin + reach_m) >= 0
                    or first_prism_hit(footprints, state.x, state.y, state.z, margin + reach_m) >= 0
                )
            )
            else 1
        )
        if n == 1:
            vehicle.step()
        elif fcs is None:
            vehicle.step(draw=False)
            power_w = power() if power is not None else 0.0
        else:  # the system sums the power after each step from here on
            run()
            fcs.set_power(0.0)
        # ------------------------------------------------ exits: contacts every physics step, control at CHECK_HZ
        if not airborne:  # the footprint clear of the ground too (the uphill rotor on a slope)
            airborne = took_off(clear) and not contact.touching(state, h, vehicle.on_ground())
        if clear < contact.near_m:
            exit_ = contact(t, state, h, vehicle.on_ground(), airborne)
        if exit_ is None and n == 1 and state.z <= top:  # a whole tick: none within reach
            exit_ = hit_building(t, state, boxes, buildings, margin) or hit_prism(
                t, state, footprints, prisms, margin
            )
        if exit_ is None and k % check_every == 0:
            exit_ = lost_control(t, state, d, airborne) or falling(t, state, d, airborne)
            if exit_ is None and battery is not None and battery.empty:
                exit_ = battery_empty(t, state, clear)
        if fcs is not None and (exit_ is not None or k % log_every == 0):
            fcs.diagnostics(d)  # the inner loops' setpoints and commands, for the log
            u = fcs.commands()
        if exit_ is not None:
            if nav is not None:
                exit_ = landed_where_meant(exit_, estimate, goal, config.goal_tolerance_m)
                log.write_nav(estimate, *nlog.note(state))
            log.write(t, state, point, d, u, h, vehicle.wind_enu(), battery_state())
            break
        # ------------------------------------------------ the log, and exits on logged steps
        if k % log_every == 0:
            if nav is not None:
                log.write_nav(estimate, *nlog.note(state))
            log.write(t, state, point, d, u, h, vehicle.wind_enu(), battery_state())
            exit_ = goal_reached(t, estimate, goal, t_end_ref, config)
            if exit_ is not None:
                if nav is not None:  # judged on the estimate; the truth's distance beside it
                    off = math.dist((state.x, state.y, state.z), goal)
                    exit_ = exit_[0], f"{exit_[1]} by the navigation's estimate, {off:.2f} m truly"
                break
        if progress is not None and t >= next_progress:
            progress(t, t_end_ref)
            next_progress += 1.0
        # ------------------------------------------------ the tick's later steps: inner loops only
        if fcs is not None and n > 1:  # in JSBSim's run
            i = int((k + 1) * dt / ref_dt)
            fcs.set_ff((points[i] if i < n_ref else hold).yaw_rate)
            for _ in range(1, n):
                run()
            tilt_steps += (n - 1) * d.tilt_limited
            if power is not None:
                power_w = fcs.get_power() + power()
            n_py = 1
        else:
            n_py = n
        for j in range(1, n_py):
            kj = k + j
            read_rates(s_in)
            tj = kj * dt
            i = int(tj / ref_dt)
            point = points[i] if i < n_ref else hold
            if nav is None:
                if kj % att_every == 0:
                    read_attitude(s_in)
                u = controller.step(s_in, point)
            else:
                nav.step_inner(s_in, est_in, kj % att_every == 0)
                if shift is not None:
                    point, shift = _shifted(point, shift, 1.0 - (tj - lift_t) / START_BLEND_S)
                u = controller.step(est_in, point)
            vehicle.set_motors(u)
            sat_steps += d.motor_saturated
            tilt_steps += d.tilt_limited
            run()
            if power is not None:
                power_w += power()
        if n > 1 and power is not None:  # the pack: the mean of the tick's steps' power
            vehicle.draw(n, power_w / n)
        k += n
        state = vehicle.state()  # the state after this step, what the next command acts on
    if fcs is not None:
        sat_steps = round(fcs.get_sat_steps())
        fcs.stop()
    k = min(k, n_steps - 1) if exit_ is None else k
    status, message = exit_ if exit_ is not None else timed_out(timeout)
    steps = k + 1
    if nlog is not None:
        nlog.flush()
    return FlightLog(
        **log.arrays(),
        status=status,
        message=message,
        seed=seed,
        duration_s=steps * dt,
        steps=steps,
        motor_saturation_frac=sat_steps / steps,
        tilt_limit_frac=tilt_steps / steps,
        wall_time_s=time.perf_counter() - t_wall,
        rate_hz=rate_hz,
        reference=reference,
        **battery_figures(battery),
        sensors=profile.name,
    )


def _tick_steps(vehicle, controller, nav, log_every: int, check_every: int) -> int:
    """Physics steps in a tick: the controller's position period (``pos_every``, the default
    cascade's), a divisor of the log's, the checks', the weather's and the filter's periods, so
    that each of them falls on a tick's first step; 1 (every step a tick) for a controller or
    a vehicle without the inner loops' read-outs (``read_rates``, ``read_attitude``) or with
    an ESC delay."""
    every = getattr(controller, "pos_every", 1)
    if getattr(vehicle, "read_rates", None) is None or getattr(vehicle, "esc_delay_steps", 1):
        return 1
    for period in (log_every, check_every, getattr(vehicle, "weather_every", 1)):
        every = math.gcd(every, period)
    if nav is not None:
        every = math.gcd(every, nav.every)
    return every


def _shifted(point, shift, w: float):
    """``point`` moved by ``w`` × ``shift`` (w from 1 down to 0), and the shift still to come
    (None once faded out)."""
    if w <= 0.0:
        return point, None
    (x, y, z), (sx, sy, sz) = point.pos, shift
    return point._replace(pos=(x + w * sx, y + w * sy, z + w * sz)), shift


def fly_scene(
    scene: Scene,
    reference: Reference,
    wind: Wind | None = None,
    seed: int = 0,
    config: FlightConfig | None = None,
    progress=None,
    *,
    rate_hz: float | None = None,
    verbose: bool = False,
    load=None,
    sensors: SensorProfile | str | None = None,
    sensor_seed: int | None = None,
) -> FlightLog:
    """:func:`fly` with the default parts: the scene's vehicle (``load``: another Loadout) at
    ``rate_hz`` (None: its own; ``verbose``: JSBSim's messages through to the terminal) under the
    cascade designed for it; ``sensors``, ``sensor_seed`` as for :func:`fly`."""
    vehicle = make_vehicle(scene, rate_hz, verbose, load)
    return fly(
        vehicle, default_controller(vehicle), reference, scene, wind, seed, config, progress,
        sensors=sensors, sensor_seed=sensor_seed,
    )  # fmt: skip

"""The cascade's inner loops inside JSBSim (flightsim.fcs) fly as the Python loops do.

The same discrete controller: the same flights, step responses and diagnostics, within
TOL_M / TOL_RAD / TOL_ESC (both are double arithmetic in the same order; the tolerances leave
room for a libm whose sin, cos or atan2 differ in the last bit between C++ and Python).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flightsim.controller import Controller
from flightsim.fcs import MIX, MOTORS, esc_outputs, fcs_system, model_with_fcs
from flightsim.parts import default_controller, make_vehicle
from flightsim.sim import FlightConfig, fly
from flightsim.trajectory import timed_reference
from flightsim.vehicles import VEHICLES, Loadout
from psoba.errors import InputError
from psoba.scene import Gust, Wind, load_scene

TOL_M, TOL_RAD, TOL_ESC = 1e-6, 1e-7, 1e-7

FLAT = """
name = "flat"
[terrain]
extent = [400.0, 400.0]
cell = 10.0
base = 200.0
[mission]
start = [20.0, 20.0, 0.0]
goal = [380.0, 380.0, 20.0]
"""


def _both(scene, ref, wind, vehicle_name, seed=1):
    logs = []
    for fcs in (False, True):
        vehicle = make_vehicle(scene, load=Loadout(VEHICLES[vehicle_name]))
        logs.append(fly(vehicle, default_controller(vehicle), ref, scene, wind, seed=seed,
                        config=FlightConfig(fcs=fcs)))  # fmt: skip
    return logs


def _same(a, b):
    assert a.status is b.status and a.steps == b.steps
    for key, tol in (("pos", TOL_M), ("vel", TOL_M), ("att", TOL_RAD), ("rates", TOL_RAD),
                     ("att_sp", TOL_RAD), ("rate_sp", TOL_RAD), ("esc", TOL_ESC)):  # fmt: skip
        assert np.abs(getattr(a, key) - getattr(b, key)).max() <= tol, key
    assert np.array_equal(a.motor_saturated, b.motor_saturated)
    assert np.array_equal(a.tilt_limited, b.tilt_limited)
    assert a.motor_saturation_frac == b.motor_saturation_frac
    assert a.tilt_limit_frac == b.tilt_limit_frac
    assert a.energy_used_wh == pytest.approx(b.energy_used_wh, rel=1e-9)


@pytest.mark.parametrize("vehicle_name", ["f450", "m300class"])
def test_a_ground_start_and_a_step_fly_the_same_in_jsbsim_as_in_python(write_scene, vehicle_name):
    """Take-off from the gear (integrators held until lift-off), a climb and a leg in a steady
    wind with turbulence and a gust."""
    scene = load_scene(write_scene(FLAT))
    g = 200.0
    ref = timed_reference(np.array([[20, 20, g], [20, 20, g + 6], [60, 24, g + 8]], float))
    wind = Wind(steady_mps=(3.0, -1.0, 0.0), turbulence=3, turbulence_wind_mps=8.0,
                gusts=(Gust(4.0, 1.0, 1.0, 6.0, (0.0, 1.0, 0.0)),))  # fmt: skip
    a, b = _both(scene, ref, wind, vehicle_name)
    _same(a, b)


@pytest.mark.parametrize("vehicle_name", ["f450", "m300class"])
def test_a_step_that_saturates_counts_the_same_saturated_steps(write_scene, vehicle_name):
    """A hover and then a 20 m sideways step of the reference with a 120° turn: the tilt and
    rate limits, the yaw authority and the mixer saturate (attitude first), the integrators
    hold; both loops count the same steps."""
    scene = load_scene(write_scene(FLAT))
    ref = timed_reference(np.array([[100, 100, 240], [101, 100, 240]], float))
    jump = ref.pos.copy()
    later = ref.t >= 0.3
    jump[later, 1] += 20.0
    yaw = np.where(later, ref.yaw + 2.1, ref.yaw)
    ref = dataclasses.replace(ref, pos=jump, yaw=yaw)
    a, b = _both(scene, ref, Wind(), vehicle_name, seed=3)
    assert a.motor_saturation_frac > 0.0 and a.tilt_limit_frac > 0.0
    _same(a, b)


@pytest.mark.parametrize("rate_hz", [1000.0, 1500.0])
def test_at_other_physics_rates_the_loops_keep_their_steps(write_scene, rate_hz):
    """At 1000 and 1500 Hz the attitude loop runs every 4th and 6th step (a step counter, not
    the toggle of 500 Hz) and the position loop every 10th and 15th: the same flight."""
    scene = load_scene(write_scene(FLAT))
    g = 200.0
    ref = timed_reference(np.array([[20, 20, g], [20, 20, g + 6], [40, 24, g + 7]], float))
    logs = []
    for fcs in (False, True):
        vehicle = make_vehicle(scene, rate_hz=rate_hz)
        controller = default_controller(vehicle)
        logs.append(fly(vehicle, controller, ref, scene, Wind(turbulence=2, turbulence_wind_mps=6.0),
                        seed=2, config=FlightConfig(fcs=fcs)))  # fmt: skip
    assert controller.att_every == round(rate_hz / 250) and controller.pos_every > 5
    _same(*logs)


def test_the_system_is_the_controller_and_loads_with_the_model():
    spec = VEHICLES["f450"]
    c = Controller(spec.plant, spec.gains, spec.limits, dt=0.002)
    xml = fcs_system(c, 14.8, esc_outputs(spec.jsbsim_root, spec.model))
    assert xml.count("<summer") == 6  # the four motors, the step counter, the saturated steps
    for name, signs in zip(MOTORS, MIX, strict=True):
        assert f'name="fcs/psoba/m-{name}-sum"' in xml and len(signs) == 3
    assert repr(spec.gains.rate_p) in xml and repr(spec.limits.rate_i_max) in xml
    path, model = model_with_fcs(spec.jsbsim_root, spec.model, xml)
    with pytest.MonkeyPatch.context() as mp:  # written once: a second call copies nothing
        mp.setattr("shutil.copytree", lambda *a, **k: pytest.fail("copied again"))
        assert model_with_fcs(spec.jsbsim_root, spec.model, xml) == (path, model)
    ((Path(path) / model) / "Aero.xml").unlink(missing_ok=True)  # an incomplete folder
    assert model_with_fcs(spec.jsbsim_root, spec.model, xml) == (path, model)
    assert (Path(path) / model / f"{model}.xml").read_text(encoding="utf-8").count("psoba") > 0
    assert esc_outputs(spec.jsbsim_root, spec.model) == [
        "fcs/front-right", "fcs/aft-left", "fcs/front-left", "fcs/aft-right"
    ]  # fmt: skip


def test_an_unwritable_temporary_folder_is_one_line(tmp_path, monkeypatch):
    spec = VEHICLES["f450"]
    c = Controller(spec.plant, spec.gains, spec.limits, dt=0.002)
    xml = fcs_system(c, 14.8, esc_outputs(spec.jsbsim_root, spec.model)) + "<!-- other -->"
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setattr("tempfile.gettempdir", lambda: str(blocker / "tmp"))
    with pytest.raises(InputError, match="set TMPDIR to a writable folder"):
        model_with_fcs(spec.jsbsim_root, spec.model, xml)


def test_a_subclass_with_its_own_step_flies_in_python():
    class Own(Controller):
        def step(self, s, ref):
            return super().step(s, ref)

    class OwnRates(Controller):
        def _rates_mix(self, p, q, r):
            return super()._rates_mix(p, q, r)

    class OwnAttitude(Controller):
        def _attitude(self, s, yaw_rate_ff):
            return super()._attitude(s, yaw_rate_ff)

    assert Own().fcs_system() is None and Controller().fcs_system() is not None
    assert OwnRates().fcs_system() is None and OwnAttitude().fcs_system() is None


def test_on_sensors_the_loops_in_jsbsim_fly_as_those_in_python(write_scene):
    """The same flight on ``standard`` sensors: the gyro's noise is drawn by JSBSim instead of
    the IMU's generator, so the flights are statistically alike, not equal: the navigation's
    error and the tracking within a tenth of the GNSS's error, the attitude error within 0.3°."""
    scene = load_scene(write_scene(FLAT))
    ref = timed_reference(np.array([[50, 50, 230], [120, 60, 232], [150, 120, 236]], float))
    logs = []
    for fcs in (False, True):
        vehicle = make_vehicle(scene, load=Loadout(VEHICLES["m300class"]))
        logs.append(fly(vehicle, default_controller(vehicle), ref, scene, Wind(), seed=1,
                        config=FlightConfig(fcs=fcs), sensors="standard", sensor_seed=3))  # fmt: skip
    a, b = (log.nav_summary() for log in logs)
    assert logs[0].status is logs[1].status
    assert abs(a["rms_position_error_m"] - b["rms_position_error_m"]) < 0.1
    assert abs(a["max_attitude_error_deg"] - b["max_attitude_error_deg"]) < 0.3
    assert b["consistent"] and np.isfinite(logs[1].nees).all()
    track = [np.abs(log.pos - log.pos_sp).max() for log in logs]
    assert abs(track[0] - track[1]) < 0.1
    assert logs[1].energy_used_wh == pytest.approx(logs[0].energy_used_wh, rel=0.01)


def test_the_imu_over_a_tick_has_the_statistics_of_its_steps():
    """``Imu.tick(n)``: the accelerometer's white noise summed over n steps has σ·√n; the
    biases start from the turn-on bias and move slowly."""
    from flightsim.sensor_models import Imu, sensor_generators
    from flightsim.sensors import sensor_profile

    spec = sensor_profile("standard").imu
    imu = Imu(spec, 0.002, sensor_generators(5)["imu"])
    ticks = np.array([imu.tick(5) for _ in range(20000)])
    sigma = spec.accel_noise_mps2_rthz / np.sqrt(0.002) * np.sqrt(5)
    assert np.allclose(ticks[:, 6:].std(axis=0), sigma, rtol=0.03)
    t = 20000 * 0.01  # the biases move from the turn-on bias by their instability and walk
    reach = [5 * (spec.gyro_bias_instability_rad_s + spec.gyro_bias_walk_rad_s2_rthz * t**0.5)] * 3 + [
        5 * (spec.accel_bias_instability_mps2 + spec.accel_bias_walk_mps3_rthz * t**0.5)
    ] * 3  # fmt: skip
    assert np.all(np.abs(ticks[:, :6] - imu.turn_on).max(axis=0) < reach)
    assert np.all(ticks[:, :6].std(axis=0) > 0.0)  # the processes run
    assert np.abs(np.diff(ticks[:, :3], axis=0)).max() < 1e-5  # rad/s per 10 ms


def test_the_gyros_white_noise_drawn_in_jsbsim_has_the_data_sheets_density():
    """The vehicle at rest on its gear, motors off: the delta angles summed in JSBSim over a
    tick are the gyro's white noise alone, σ = density / √dt per step, σ·dt·√5 over 5 steps."""
    import math

    from flightsim.sensors import sensor_profile

    scene = load_scene("paper")
    v = make_vehicle(scene, load=Loadout(VEHICLES["m300class"]))
    c = default_controller(v)
    sigma = sensor_profile("standard").imu.gyro_noise_rad_s_rthz / math.sqrt(v.dt)
    v.use_fcs(c.fcs_system(v.motor_volts, v.esc_outputs, sigma))
    v.reset(0.0, 0.0, v.gear_m, 0.0, 0.0, 0.0, 1)
    link = v.fcs
    link.start(c, v.state(), True, v.pack_ratio)
    link.nodes["u0"].set_double_value(0.0)  # motors off: the body at rest
    link.seed_noise(7)
    link.imu_deltas([0.0, 0.0, 0.0])
    sums = []
    for k in range(20_000):
        v.fdm.run()
        if k % 5 == 4:
            sums.append(link.imu_deltas([0.0, 0.0, 0.0])[:3])
    s = np.array(sums)
    expected = sigma * v.dt * math.sqrt(5)
    assert np.allclose(s.std(axis=0), expected, rtol=0.05)  # 4000 samples: σ's error 1.1 %
    assert np.all(np.abs(s.mean(axis=0)) < 5 * expected / math.sqrt(len(s)))

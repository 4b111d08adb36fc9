"""Vehicles as data: the specs, our m300class model, its battery, the checks that read them."""

import math

import numpy as np
import pytest

from flightsim.atmosphere import density_kg_m3, temperature_offset_k
from flightsim.battery import Battery
from flightsim.exits import ExitStatus
from flightsim.frames import G, TangentPlane
from flightsim.parts import default_controller, make_vehicle, scene_loadout
from flightsim.sim import fly
from flightsim.trajectory import SpeedLimits, timed_reference
from flightsim.vehicle import Quadcopter
from flightsim.vehicles import VEHICLES, Loadout, vehicle_spec
from psoba.errors import InputError
from psoba.scene import load_scene
from validation.checks import FlyLimits, battery_checks

PLANE = TangentPlane(36.5, -84.0)


def test_unknown_vehicle_lists_the_known_ones():
    with pytest.raises(InputError, match="known vehicles: f450, m300class"):
        vehicle_spec("m600")


@pytest.mark.parametrize(
    "payload, soc", [(-0.1, 1.0), (2.71, 1.0), (1.0, 0.0), (1.0, 1.01), (math.nan, 1.0)]
)
def test_a_loadout_outside_the_makers_figures_is_refused(payload, soc):
    with pytest.raises(InputError):
        Loadout(vehicle_spec("m300class"), payload, soc)


def test_the_m300class_model_loads_as_format_2_without_warnings():
    from flightsim.vehicle import _logger

    before = len(_logger(False).records)
    q = Quadcopter(PLANE, load=Loadout(vehicle_spec("m300class"), 2.7))
    text = "\n".join(q.log.records[before:])
    assert "INCOMPATIBLE" not in text and "Failed to tie" not in text
    q.reset(0.0, 0.0, 500.0, 0.0, 0.0, 0.5, seed=0)
    assert q.fdm.get_property_value("inertia/mass-slugs") * 14.5939 == pytest.approx(9.0, abs=1e-3)
    fp = q.footprint  # 895 mm wheelbase, 21-in propellers
    assert fp.rotor_radius_m == pytest.approx(0.895 / 2 + 0.2667, abs=1e-3)
    assert q.spec.mtow_kg == pytest.approx(9.0)


def test_the_pack_integrates_charge_and_its_circuit():
    spec = vehicle_spec("m300class").pack
    assert spec.energy_wh == pytest.approx(548.0, rel=0.02)  # 2 × 274 Wh
    b = Battery(spec, 0.01)
    for _ in range(6000):  # 60 s at 600 W of motor power
        b.step(600.0)
    i = b.current_a
    # the charge drawn is the current's integral (nearly constant at constant power)
    assert (1.0 - b.soc) * spec.capacity_ah * 3600 == pytest.approx(i * 60.0, rel=0.01)
    # the RC pair settles to i·R1 after many time constants (R1·C1 = 20 s): three here
    assert b.v1 == pytest.approx(i * spec.r1_ohm * (1 - math.exp(-3.0)), rel=0.02)
    assert b.voltage_v == pytest.approx(b.ocv() - i * spec.r0_ohm - b.v1, rel=1e-9)
    assert i == pytest.approx(
        (600.0 / spec.esc_efficiency + spec.avionics_w) / b.voltage_v, rel=0.01
    )


def _hover(name, payload=0.0, soc=1.0):
    scene = load_scene("paper")
    load = Loadout(vehicle_spec(name), payload, soc)
    v = make_vehicle(scene, load=load)
    c = default_controller(v)
    x, y = 50.0, 50.0
    z = float(scene.terrain.height(np.array([x, y]))) + 30.0
    path = np.array([[x, y, z], [x + 0.5, y, z]])
    ref = timed_reference(path, SpeedLimits(cruise_mps=0.5))
    return fly(v, c, ref, scene, seed=0), v


def test_m300class_hovers_at_its_identified_throttle_and_draws_about_600_w():
    log, _ = _hover("m300class")
    assert log.status is ExitStatus.COMPLETED, log.message
    assert float(np.median(log.esc[len(log.t) // 2 :])) == pytest.approx(0.49, abs=0.02)
    p = log.battery_v * log.battery_a
    assert 520.0 < float(np.median(p[len(p) // 2 :])) < 680.0  # 548 Wh in 55 min ≈ 600 W
    assert 0 < log.energy_used_wh and log.battery_remaining_frac < 1.0


def test_an_empty_pack_ends_the_flight_with_its_own_status():
    log, _ = _hover("m300class", soc=0.0005)
    assert log.status is ExitStatus.BATTERY_EMPTY and log.status.terminated
    assert log.message.endswith(" m above the ground")  # where: by the height over the terrain
    assert 28.0 < float(log.message.split(", ")[-1].split(" m ")[0]) < 31.0  # hovering 30 m up
    lim = FlyLimits.for_vehicle(vehicle_spec("m300class"))
    (reserve, wind) = battery_checks(log, lim)
    assert reserve.id == "battery_reserve" and not reserve.passed and reserve.value == 0.0
    assert wind.passed and wind.limit == 15.0


def test_the_check_limits_of_the_vehicle_come_from_its_spec():
    for name, spec in VEHICLES.items():
        lim = FlyLimits.for_vehicle(spec)
        assert lim.max_tilt_deg == spec.max_tilt_deg and lim.max_wind_mps == spec.max_wind_mps
        assert lim.max_climb_mps == spec.max_climb_mps, name
    assert FlyLimits.for_vehicle(vehicle_spec("f450")) == FlyLimits()  # the F450's are the defaults


def test_real_dem_flies_the_police_drone_and_paper_the_f450():
    real = scene_loadout(load_scene("real_dem"))
    assert real.spec.name == "m300class" and real.payload_kg == 1.0
    assert real.plant.hover_throttle > vehicle_spec("m300class").plant.hover_throttle
    assert scene_loadout(load_scene("paper")).spec.name == "f450"
    assert scene_loadout(load_scene("real_dem"), "f450").payload_kg == 0.0
    assert real.mass_kg * G > 0


@pytest.mark.parametrize("temperature_c", [None, -20.0, 15.0, 45.0])
def test_the_controllers_air_is_the_vehicles_at_the_start_and_above_it(temperature_c):
    """The standard atmosphere offset to the air at the start (``flightsim.atmosphere``) is
    JSBSim's air there and 1.5 km above it (``atmosphere/delta-T``, set by the vehicle from the
    same temperature); the controller's hover throttle at the start is the thrust curve's at
    m·g·ρ₀/ρ there, ρ₀ the air it was identified in."""
    q = Quadcopter(PLANE, load=Loadout(vehicle_spec("m300class")), air_temperature_c=temperature_c)
    c, z0 = default_controller(q), 3600.0
    assert c.air_temperature_c == temperature_c
    c.start_at(z0)
    q.reset(0.0, 0.0, z0, 0.0, z0 - 100.0, c.hover_throttle, seed=0)
    offset = temperature_offset_k(temperature_c, z0)
    air = []
    for z in (z0, z0 + 1500.0):
        q.fdm["ic/h-sl-ft"] = z / 0.3048
        q.fdm.run_ic()
        air.append(q.fdm["atmosphere/rho-slugs_ft3"] * 14.59390294 / 0.3048**3)
        assert density_kg_m3(z, offset) == pytest.approx(air[-1], rel=1e-5), z
    p = c.plant
    hover = p.throttle(p.mass_kg * G / 4.0 * p.air_density_kg_m3 / air[0])
    assert c.hover_throttle == pytest.approx(hover, rel=1e-4)
    assert c.hover_throttle > p.hover_throttle + 0.05  # thinner air than at 500 m


def test_m300class_holds_its_height_at_its_tilt_limit_in_a_20_mps_headwind():
    """Asked for 10 m/s into a 20 m/s wind (23 m/s at 30 m: 33 m/s of airspeed, beyond its
    23 m/s), the vehicle flies at its 30° tilt limit; its rotors, tilted into the relative
    wind, give about 60 % of the thrust the static thrust curve promises, and the vertical
    loop makes it up instead of sinking."""
    from flightsim.trajectory import ReferencePoint

    q = Quadcopter(PLANE, load=Loadout(vehicle_spec("m300class"), 1.0))
    c = default_controller(q)
    q.reset(0.0, 0.0, 30.0, math.pi, 0.0, c.hover_throttle, seed=0)
    q.set_wind((20.0, 0.0, 0.0))
    q.set_turbulence(0, 0.0)
    s, limited, thrust_sp, thrust = q.state(), 0, [], []
    n = round(35.0 / q.dt)
    for k in range(n):
        if k % q.weather_every == 0:
            q.update_weather(s.z, s)
        t = k * q.dt
        ref = ReferencePoint((-10.0 * t, 0.0, 30.0), (-10.0, 0.0, 0.0), (0.0,) * 3, math.pi)
        q.set_motors(c.step(s, ref))
        q.step()
        s = q.state()
        limited += c.diagnostics.tilt_limited
        if k > n // 2:
            thrust_sp.append(c.diagnostics.thrust_sp_n)
            thrust.append(sum(q.fdm[f"propulsion/engine[{i}]/thrust-lbs"] for i in range(4)))
    assert limited > 0.9 * n  # at its tilt limit
    assert -10.0 * 35.0 < s.x < -50.0  # it moves into the wind, slower than asked
    assert abs(s.z - 30.0) < 1.0  # it holds its height (it sank 14 m in 35 s before)
    ratio = float(np.mean(thrust)) * 4.4482216 / float(np.mean(thrust_sp))
    assert 0.5 < ratio < 0.7


HEADWIND = """
name = "headwind"
[terrain]
extent = [1000.0, 1000.0]
cell = 10.0
base = 300.0
[mission]
start = [200.0, 500.0, 0.0]
goal = [800.0, 500.0, 30.0]
cruise_speed = 10.0
[airspace]
ceiling_agl = 120.0
min_clearance = 10.0
[wind]
steady = [-20.0, 0.0, 0.0]
[vehicle]
model = "m300class"
"""


def test_a_20_mps_wind_makes_m300class_unflyable_for_the_wind_not_by_a_crash(tmp_path):
    import json

    from validation.cli import main

    scene = tmp_path / "headwind.toml"
    scene.write_text(HEADWIND)
    argv = ["--scene", str(scene), "--pop", "10", "--iterations", "3", "--no-recording"]
    assert main([*argv, "--quiet", "--out", str(tmp_path / "o")]) == 1
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    by = {c["id"]: c for c in report["checks"]}
    assert not by["mean_wind"]["passed"] and by["mean_wind"]["limit"] == 15.0
    assert by["mean_wind"]["value"] > 18.0
    assert by["crash_or_loss_of_control"]["passed"]  # no crash, no loss of control
    assert not report["flight"]["crashed"] and report["verdict"] != "flyable"
    assert report["flight"]["tilt_limit_frac"] > 0.5


SPOOL_SCENE = """
name = "spool"
[terrain]
extent = [300.0, 200.0]
cell = 5.0
base = 300.0
[mission]
start = [50.0, 100.0, 0.0]
goal = [250.0, 100.0, 0.0]
cruise_speed = 8.0
[airspace]
min_clearance = 10.0
[vehicle]
model = "m300class"
[sensors]
profile = "ideal"
"""


def test_a_ground_start_spools_the_motors_up_instead_of_stalling_them(write_scene):
    """From rest on the gear the collective rises from idle over SPOOL_UP_S (PX4's spool-up): no
    stall current (a hover's command into stopped motors drew some 650 A from a 12S pack)."""
    from flightsim.controller import SPOOL_UP_S
    from validation import pipeline

    o = pipeline.run(load_scene(write_scene(SPOOL_SCENE)), "psoba", 1)
    log = o.log
    hover_a = float(np.median(log.battery_a[len(log.t) // 3 : 2 * len(log.t) // 3]))
    first = log.t <= 2.0 * SPOOL_UP_S
    assert float(log.battery_a[first].max()) < 4.0 * hover_a
    assert log.min_battery_voltage_v > 0.95 * float(log.battery_v[0])
    mean_esc = log.esc[first].mean(axis=1)
    assert mean_esc[0] < 0.15  # near idle at the start, not a hover's 0.5
    assert o.verdict == "flyable", [c.id for c in o.checks if not c.passed]

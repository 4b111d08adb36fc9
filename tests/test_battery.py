"""The pack in the cold: Arrhenius resistances, the datasheet's capacity derating, the cells'
heat, the preheat of the M300 class's packs, the air temperature in JSBSim and in the report."""

import json
import math

import pytest

from flightsim.battery import THERMAL_EVERY, Battery, PackSpec, capacity_factor
from flightsim.frames import TangentPlane
from flightsim.vehicle import Quadcopter
from flightsim.vehicles import Loadout, vehicle_spec
from psoba.errors import InputError
from psoba.scene import Weather
from validation.cli import main

F450 = vehicle_spec("f450").pack
M300 = vehicle_spec("m300class").pack


def _law(t_c: float, ea: float) -> float:
    return math.exp(ea / 8.314 * (1 / (t_c + 273.15) - 1 / 298.15))


@pytest.mark.parametrize("t_c", [-20.0, -10.0, 0.0, 15.0, 25.0, 40.0])
def test_the_resistances_follow_arrhenius_and_the_time_constant_stays(t_c):
    r0, r1, c1, _ = M300.circuit(t_c)
    assert r0 == pytest.approx(M300.r0_ohm * _law(t_c, 20_000.0), rel=1e-12)
    assert r1 == pytest.approx(M300.r1_ohm * _law(t_c, 35_000.0), rel=1e-12)
    assert r1 * c1 == pytest.approx(M300.r1_ohm * M300.c1_f, rel=1e-12)
    b = Battery(F450, 0.002, 1.0, t_c)  # no preheat: the cells start at the air's temperature
    assert b.r0_ohm == pytest.approx(F450.r0_ohm * _law(t_c, 20_000.0), rel=1e-12)


def test_the_cold_multiplies_the_resistances_as_stated():
    r0, r1, _, _ = M300.circuit(-10.0)
    # within the ×2–3 at −10 °C gathered for the vehicle
    assert r0 / M300.r0_ohm == pytest.approx(2.92, abs=0.01)
    assert r1 / M300.r1_ohm == pytest.approx(6.54, abs=0.01)


def test_the_capacity_follows_the_datasheet_points():
    pts = {-30.0: 0.60, -20.0: 0.60, -10.0: 0.75, 0.0: 0.80, 15.0: 0.92, 25.0: 1.0, 50.0: 1.0}
    for t_c, f in pts.items():
        assert capacity_factor(t_c) == pytest.approx(f, abs=1e-12)
    assert M300.circuit(-10.0)[3] == pytest.approx(0.75 * M300.capacity_ah)


def _discharge(spec: PackSpec, air_c, watts: float, dt: float = 0.01):
    b = Battery(spec, dt, 1.0, air_c)
    b.step(watts)
    first_sag = b.ocv() - b.voltage_v
    n = 0
    while not b.empty:
        b.step(watts)
        n += 1
    return n * dt, first_sag, b


def test_the_lowest_voltage_is_the_monitors_not_a_steps_inrush():
    """A 2 ms inrush of 3.5 kW (stalled motors at spin-up) collapses the terminal voltage for
    that step; the lowest voltage reported is the 1 s low-pass a battery monitor acts on, which
    a sag that lasts sets (as the voltage under a held load) and such a spike does not."""
    dt = 0.002
    b = Battery(F450, dt, 1.0, -20.0)
    for _ in range(20):
        b.step(50.0)
    b.step(3500.0)  # one step: the stalled motors
    spike = b.voltage_v
    for _ in range(int(2.0 / dt)):
        b.step(50.0)
    rest = b.voltage_v
    assert spike < 0.5 * rest  # the step itself collapsed
    assert b.min_voltage_v > rest - 0.02 * F450.full_v  # not set by it
    held = Battery(F450, dt, 1.0, -20.0)
    vs = [held.step(400.0) for _ in range(int(5.0 / dt))]  # 5 s at 400 W: the voltage falls
    # a sag that lasts sets it, one time constant late at most: between the voltage now and 1.5 s ago
    assert vs[-1] < held.min_voltage_v < vs[-int(1.5 / dt)] < vs[0] - 1.0
    # over held steps (a tick's draw) the filter is exact: 10 steps at once as 10 single ones
    one, ten = Battery(F450, dt, 1.0), Battery(F450, dt, 1.0)
    for _ in range(10):
        one.step(300.0)
    ten.step(300.0, 10)
    assert ten.filtered_v == pytest.approx(one.filtered_v, abs=0.05)


def test_the_cold_shortens_the_endurance_and_sags_the_voltage_more():
    warm = _discharge(F450, 25.0, 150.0)
    zero = _discharge(F450, 0.0, 150.0)
    cold = _discharge(F450, -10.0, 150.0)
    assert warm[0] > zero[0] > cold[0]  # time to empty
    assert cold[1] > zero[1] > warm[1]  # the voltage sag at the first step
    assert cold[2].min_voltage_v < zero[2].min_voltage_v < warm[2].min_voltage_v
    # the cold pack warms by its losses as it flies: it gives more than its take-off capacity
    assert cold[2].temperature_c > -10.0
    assert cold[0] > 0.75 * warm[0]


def test_a_pack_without_an_air_temperature_is_the_circuit_as_given():
    b = Battery(M300, 0.002)
    for _ in range(10 * THERMAL_EVERY):
        b.step(600.0)
    assert b.temperature_c == 25.0 and b.r0_ohm == M300.r0_ohm and b.capacity_ah == M300.capacity_ah


def test_the_m300_class_pack_is_preheated_and_cools_in_the_cold_air():
    assert M300.takeoff_temperature_c(-10.0) == 15.0 and M300.takeoff_temperature_c(20.0) == 20.0
    assert F450.takeoff_temperature_c(-10.0) == -10.0
    idle = PackSpec(**{**M300.__dict__, "avionics_w": 0.0})  # no current, no heat
    dt = 0.01
    b = Battery(idle, dt, 1.0, -10.0)
    assert b.temperature_c == 15.0
    steps = 600 * THERMAL_EVERY  # 300 s
    for _ in range(steps):
        b.step(0.0)
    tau = idle.heat_capacity_j_k / idle.heat_transfer_w_k
    assert b.temperature_c == pytest.approx(-10.0 + 25.0 * math.exp(-steps * dt / tau), rel=1e-9)
    assert b.takeoff_temperature_c == 15.0


def test_the_pack_warms_by_its_losses_in_warm_air():
    _, _, b = _discharge(M300, 25.0, 550.0)
    assert 25.0 < b.temperature_c < 35.0


def test_a_weather_outside_its_range_is_refused():
    with pytest.raises(InputError, match="weather temperature_c"):
        Weather(-40.0)


def test_the_air_temperature_reaches_jsbsims_atmosphere():
    plane = TangentPlane(36.5, -84.0)
    load = Loadout(vehicle_spec("m300class"))
    std, cold = Quadcopter(plane, load=load), Quadcopter(plane, load=load, air_temperature_c=-10.0)
    for q in (std, cold):
        q.reset(0.0, 0.0, 600.0, 0.0, 590.0, 0.0, seed=0)
        q.step()
    t_cold = cold.fdm["atmosphere/T-R"] / 1.8 - 273.15
    t_std = std.fdm["atmosphere/T-R"] / 1.8 - 273.15
    assert t_cold == pytest.approx(-10.0, abs=0.01) and t_std == pytest.approx(11.1, abs=0.1)
    rho = cold.fdm["atmosphere/rho-slugs_ft3"] / std.fdm["atmosphere/rho-slugs_ft3"]
    p = cold.fdm["atmosphere/P-psf"] / std.fdm["atmosphere/P-psf"]  # a colder column below
    assert p == pytest.approx(1.0, abs=0.01)
    assert rho == pytest.approx(p * (t_std + 273.15) / (t_cold + 273.15), rel=1e-6)
    assert rho > 1.07  # 7 % denser air: more thrust and drag
    assert cold.battery.temperature_c == 15.0 and std.battery.temperature_c == 25.0


COLD_SCENE = """
name = "cold"
[terrain]
extent = [400.0, 400.0]
cell = 10.0
base = 1000.0
[mission]
start = [100.0, 200.0, 0.0]
goal = [300.0, 200.0, 20.0]
cruise_speed = 8.0
[airspace]
min_clearance = 10.0
[weather]
temperature_c = TEMP
[vehicle]
model = "m300class"
"""


def test_the_report_names_the_air_and_the_packs_temperature(tmp_path):
    scene = tmp_path / "cold.toml"
    scene.write_text(COLD_SCENE.replace("TEMP", "-10.0"))
    argv = ["--scene", str(scene), "--pop", "10", "--iterations", "3", "--nodes", "8"]
    assert main([*argv, "--no-recording", "--quiet", "--out", str(tmp_path / "o")]) in (0, 1)
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    f = report["flight"]
    assert report["weather"] == {"temperature_c": -10.0}
    assert f["battery_takeoff_temperature_c"] == 15.0  # preheated
    assert -10.0 < f["battery_temperature_c"] < 15.0  # cooling in the air


@pytest.mark.parametrize(
    "value, fragment",
    [("-40.0", "-40 is outside [-20, 50] °C"), ('"cold"', "is not a finite number")],
)
def test_a_scene_temperature_that_cannot_be_is_one_line_and_exit_2(
    tmp_path, capsys, value, fragment
):
    scene = tmp_path / "cold.toml"
    scene.write_text(COLD_SCENE.replace("TEMP", value))
    assert main(["--scene", str(scene), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "weather.temperature_c" in err and fragment in err
    assert not (tmp_path / "o").exists()

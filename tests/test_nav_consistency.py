"""The filter is consistent only if its NEES is and no position axis is beyond its own 3σ for
more than 5 % of the flight: the 9-degree NEES can hide one axis that is off (a barometer's
error on a hot day kept the vertical estimate beyond 3σ for 29 % of a flight that passed)."""

from dataclasses import replace

import numpy as np

from flightsim.log import BEYOND_3SIGMA_MAX
from flightsim.sim import FlightConfig, fly_scene
from flightsim.trajectory import timed_reference
from psoba.scene import Wind, load_scene
from validation.cli_text import navigation_summary

FLAT = """
name = "flat"
[terrain]
extent = [300.0, 300.0]
cell = 10.0
base = 100.0
[mission]
start = [20.0, 20.0, 30.0]
goal = [250.0, 20.0, 30.0]
"""


def test_one_axis_beyond_its_3_sigma_makes_the_filter_inconsistent(write_scene):
    scene = load_scene(write_scene(FLAT))
    line = np.array([[20.0, 20.0, 130.0], [250.0, 20.0, 130.0]])
    cfg = FlightConfig(log_hz=50.0)
    log = fly_scene(scene, timed_reference(line), Wind(), seed=0, sensors="standard", config=cfg)
    nav = log.nav_summary()
    assert nav["consistent"] and max(nav["beyond_3sigma_frac"]) <= BEYOND_3SIGMA_MAX, nav
    assert "beyond its 3σ" not in navigation_summary("standard", nav)
    # the vertical estimate 4σ off over the last 30 % of the flight: the NEES is as it was
    est = log.est_pos.copy()
    late = np.arange(len(est)) >= int(0.7 * len(est))
    est[late, 2] += 4.0 * log.est_sigma_pos[late, 2]
    off = replace(log, est_pos=est).nav_summary()
    assert off["nees_mean"] == nav["nees_mean"]
    assert (
        off["beyond_3sigma_frac"][2] > 0.25
        and off["beyond_3sigma_frac"][:2] == nav["beyond_3sigma_frac"][:2]
    )
    assert not off["consistent"]
    words = navigation_summary("standard", off)
    assert "NOT consistent (beyond its 3σ: up 30 % of the flight)" in words, words

"""Shared fixtures: scene files written by the tests themselves; Hypothesis's examples drawn
the same on every run and machine (derandomized, no example database), so that a run of the
suite is repeatable."""

import textwrap
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("repeatable", derandomize=True, database=None)
settings.load_profile("repeatable")

BASE_SCENE = """
name = "flat"
[terrain]
extent = [200.0, 100.0]
cell = 5.0
base = 50.0
[[terrain.peaks]]
center = [100.0, 50.0]
height = 30.0
spread = [20.0, 20.0]
[mission]
start = [10.0, 10.0, 5.0]
goal = [190.0, 90.0, 5.0]
[airspace]
ceiling_agl = 80.0
min_clearance = 1.0
[[buildings]]
center = [40.0, 60.0]
size = [10.0, 20.0, 15.0]
[[no_fly]]
center = [150.0, 30.0]
radius = 10.0
[[no_fly]]
center = [60.0, 20.0]
radius = 8.0
shape = "cone"
height = 40.0
[[threats]]
center = [120.0, 80.0, 10.0]
radius = 5.0
factor = 2.0
"""


# a small flat scene with a ground start and an ideal-sensor flight of about a minute: the
# command-line tests' own
CLI_SCENE = """name = "base"
[terrain]
extent = [200.0, 200.0]
cell = 2.0
base = 0.0
[mission]
start = [20.0, 20.0, 0.0]
goal = [180.0, 170.0, 10.0]
cruise_speed = 5.0
[airspace]
ceiling_agl = 60.0
min_clearance = 3.0
[sensors]
profile = "ideal"
"""
QUICK = ["--pop", "10", "--iterations", "5", "--replan", "0", "--no-recording"]


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """The path of ``CLI_SCENE`` written once for the module."""
    p = tmp_path_factory.mktemp("scene") / "base.toml"
    p.write_text(CLI_SCENE)
    return p


@pytest.fixture
def write_scene(tmp_path):
    """write_scene(text=BASE_SCENE, replace={old: new}) -> Path of a scene file."""

    def _write(
        text: str = BASE_SCENE, replace: dict[str, str] | None = None, name="scene.toml"
    ) -> Path:
        body = textwrap.dedent(text)
        for old, new in (replace or {}).items():
            assert old in body, f"test bug: {old!r} not in the scene text"
            body = body.replace(old, new)
        p = tmp_path / name
        p.write_text(body)
        return p

    return _write

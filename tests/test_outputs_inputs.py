"""No output overwrites an input: the scene file, its DEM and GIS files, the gates file and the
baseline are refused as --junit or as a file the run writes in --out (exit 2, one line), and a
mission that starts neither on the ground nor clear of it is refused before it flies."""

import json
from types import SimpleNamespace

import numpy as np
from conftest import CLI_SCENE

from validation.cli import main
from validation.dossier_provenance import input_files

SCENE = """
name = "inputs"
[terrain]
dem = "flight.npz"
[mission]
start = [20.0, 20.0, 0.0]
goal = [380.0, 300.0, 10.0]
[airspace]
ceiling_agl = 60.0
min_clearance = 3.0
[sensors]
profile = "ideal"
"""

ZONE = {
    "type": "FeatureCollection",
    "features": [
        {
            "type": "Feature",
            "properties": {},
            "geometry": {
                "type": "Polygon",
                "coordinates": [[[200, 150], [220, 150], [220, 170], [200, 170], [200, 150]]],
            },
        }
    ],
}


def _scene(folder):
    """A scene whose DEM bears the name of one of the run's outputs."""
    folder.mkdir()
    np.savez(folder / "flight.npz", elevation=np.full((40, 50), 100.0), cell_m=10.0)
    scene = folder / "inputs.toml"
    scene.write_text(SCENE)
    return scene


def test_the_inputs_are_the_scene_its_dem_its_gis_files_the_gates_and_the_baseline(tmp_path):
    folder = tmp_path / "s"
    _scene(folder)
    (folder / "zone.geojson").write_text(json.dumps(ZONE))
    scene = folder / "gis.toml"
    scene.write_text(SCENE + '[[no_fly]]\nfile = "zone.geojson"\n')
    got = input_files(SimpleNamespace(path=str(scene)), (tmp_path / "g.toml", "the gates file"))
    assert got == {
        scene: "the scene file",
        folder / "flight.npz": "the scene's DEM",
        folder / "zone.geojson": "a GIS file of the scene",
        tmp_path / "g.toml": "the gates file",
    }
    assert input_files(SimpleNamespace(path=None), (None, "the baseline")) == {}


def _same(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_out_holding_the_scenes_own_files_is_refused(tmp_path, capsys):
    scene = _scene(tmp_path / "s")
    before = _same(tmp_path / "s")
    argv = ["--scene", str(scene), "--pop", "6", "--iterations", "2", "--replan", "0"]
    assert main([*argv, "--no-recording", "--quiet", "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "would overwrite the scene's DEM" in err[0], err
    assert _same(tmp_path / "s") == before  # nothing was written over the inputs


def test_junit_onto_an_input_is_refused(tmp_path, capsys):
    scene = _scene(tmp_path / "s")
    gates = tmp_path / "gates.toml"
    gates.write_text('[gates]\n"plan.length_m" = { max = 100000 }\n')
    argv = ["--scene", str(scene), "--pop", "6", "--iterations", "2", "--replan", "0"]
    argv += ["--no-recording", "--quiet", "--gates", str(gates), "--out", str(tmp_path / "o")]
    for victim, what in (
        (scene, "the scene file"),
        (tmp_path / "s" / "flight.npz", "the scene's DEM"),
        (gates, "the gates file"),
    ):
        before = victim.read_bytes()
        assert main([*argv, "--junit", str(victim)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"would overwrite {what}" in err[0], err
        assert victim.read_bytes() == before


def test_a_start_over_a_slope_too_low_to_clear_it_is_refused(write_scene, tmp_path, capsys):
    # 0.31 m above a 46° slope: above the 0.3 m of a ground start, so the flight would begin
    # hovering there, but the ground rises 0.37 m within the F450's rotor radius
    slope = "[[terrain.peaks]]\ncenter = [20.0, 120.0]\nheight = 150.0\nspread = [1000.0, 120.0]\n"
    scene = write_scene(CLI_SCENE.replace("[20.0, 20.0, 0.0]", "[20.0, 20.0, 0.31]") + slope)
    argv = ["--scene", str(scene), "--pop", "6", "--iterations", "2", "--replan", "0"]
    assert main([*argv, "--no-recording", "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "its gear or rotors would touch it" in err[0], err
    assert not (tmp_path / "o" / "report.json").exists()
    # a flown campaign refuses it before its runs, as validate does (it once failed every run)
    camp = ["campaign", "--scene", str(scene), "--runs", "1", "--algorithms", "ba", "--fly"]
    assert (
        main([*camp, "--pop", "6", "--iterations", "2", "--quiet", "--out", str(tmp_path / "c")])
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "its gear or rotors would touch it" in err[0], err
    assert not (tmp_path / "c").exists()


def test_a_goal_held_too_low_over_a_slope_is_refused(write_scene, tmp_path, capsys):
    # the goal 0.31 m over the 46° slope: the flight would end holding there, its uphill rotor
    # on the ground (it once "landed at the goal" on a cliff and passed)
    slope = "[[terrain.peaks]]\ncenter = [20.0, 120.0]\nheight = 150.0\nspread = [1000.0, 120.0]\n"
    text = CLI_SCENE.replace("[180.0, 170.0, 10.0]", "[180.0, 20.0, 0.31]")
    scene = write_scene(text.replace("[20.0, 20.0, 0.0]", "[20.0, 120.0, 0.0]") + slope)
    argv = ["--scene", str(scene), "--pop", "6", "--iterations", "2", "--replan", "0"]
    assert main([*argv, "--no-recording", "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the goal is 0.31 m above the ground" in err[0], err
    assert "end on the ground" in err[0] and not (tmp_path / "o").exists()


def test_junit_onto_a_file_the_run_removes_is_refused(tmp_path, capsys):
    # --no-recording removes an old <scene>.rrd in --out: a JUnit file there was written, then removed
    out = tmp_path / "o"
    argv = ["--scene", "paper", "--pop", "6", "--iterations", "2", "--replan", "0", "--quiet"]
    argv += ["--no-recording", "--out", str(out), "--junit", str(out / "paper.rrd")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--junit" in err[0] and "paper.rrd" in err[0], err
    assert not out.exists()

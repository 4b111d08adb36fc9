"""What is printed and reported of the turbulence is what is flown (W20 and its σ, MIL-F-8785C's
low-altitude category), never the Milspec severity's words; and a cruise above the vehicle's top
speed is refused before planning."""

from __future__ import annotations

import math

import pytest

from psoba.scene import Wind
from validation.weather_text import (
    KT,
    describe_wind,
    turbulence_category,
    turbulence_figures,
    w20_warning,
    weather_phrase,
)


@pytest.mark.parametrize(
    ("w20", "category"),
    [
        (0.0, "below light"),
        (7.0, "below light"),
        (15 * KT, "light"),
        (7.7, "light"),
        (10.0, "between light and moderate"),
        (30 * KT, "moderate"),
        (15.0, "moderate"),  # 29.2 kt: within 1 kt of 30
        (20.0, "between moderate and severe"),
        (45 * KT, "severe"),
        (23.1, "severe"),
        (30.0, "above severe"),
    ],
)
def test_the_category_is_mil_f_8785cs_for_the_wind_at_20_ft(w20, category):
    assert turbulence_category(w20) == category


def test_the_category_figures_are_15_30_and_45_knots():
    assert (round(15 * KT, 2), round(30 * KT, 2), round(45 * KT, 2)) == (7.72, 15.43, 23.15)


@pytest.mark.parametrize("severity", range(1, 8))
def test_every_severity_says_the_same_for_the_same_w20(severity):
    w = Wind((6.0, 0.0, 0.0), severity, 10.0)
    words = describe_wind(w)
    assert words == (
        "6 m/s from the west, turbulence between light and moderate (W20 10 m/s at 20 ft, "
        f"σ_w 1 m/s; Milspec {severity} only turns it on)"
    )
    phrase = weather_phrase(w)
    assert phrase == (
        "in a 6 m/s wind from the west and turbulence between light and moderate "
        "(W20 10 m/s at 20 ft, σ_w 1 m/s)"
    )
    for old in ("very light", "extreme", "severe"):
        assert old not in words and old not in phrase


def test_the_sigmas_are_the_flown_models():
    from flightsim.turbulence import dryden_params

    fig = turbulence_figures(Wind(turbulence=6, turbulence_wind_mps=23.1), 76.0)
    su, sv, sw = dryden_params(76.0, 23.1)[:3]
    assert fig["category"] == "severe"
    assert fig["sigma_w_mps"] == pytest.approx(sw) == pytest.approx(2.31)
    assert fig["sigma_uv_mps"] == pytest.approx(su) == pytest.approx(sv)
    assert fig["sigma_uv_mps"] > fig["sigma_w_mps"]  # σ_u/σ_w > 1 below 1000 ft
    assert "σ_u = σ_v 3.4 m/s at 76 m" in describe_wind(
        Wind(turbulence=6, turbulence_wind_mps=23.1), 76.0
    )
    assert turbulence_figures(Wind()) is None
    assert "height_agl_m" not in turbulence_figures(Wind(turbulence=1, turbulence_wind_mps=5.0))


def test_a_severe_crash_cause_names_the_w20_not_the_severity():
    phrase = weather_phrase(Wind(turbulence=1, turbulence_wind_mps=23.0))
    assert phrase == "in severe turbulence (W20 23 m/s at 20 ft, σ_w 2.3 m/s)"


@pytest.mark.parametrize(
    ("wind", "warns"),
    [
        (Wind(turbulence=3, turbulence_wind_mps=10.0), "in calm air"),
        (Wind((14.0, 0.0, 0.0), 3, 4.0), "but the steady wind is 13 m/s at 20 ft"),
        (Wind((14.0, 0.0, 0.0), 3, 10.0), None),  # 13.05 against 10: within 1.5
        (Wind((10.0, 0.0, 0.0), 3, 10.0 * 0.932), None),
        (Wind((10.0, 0.0, 0.0)), None),  # no turbulence, nothing to agree
    ],
)
def test_a_w20_far_from_the_steady_wind_at_20_ft_is_warned_of(wind, warns):
    line = w20_warning(wind)
    if warns is None:
        assert line is None
    else:
        assert warns in line and "\n" not in line and "MIL-F-8785C" in line


def test_the_consistent_w20_is_the_profiles_wind_at_20_ft():
    from flightsim.turbulence import H20_M, wind_factor

    assert (
        wind_factor(H20_M)
        == pytest.approx((6.096 / 10) ** (1 / 7))
        == pytest.approx(0.932, abs=5e-4)
    )
    assert math.isclose(wind_factor(H20_M) * 14.0, 13.05, abs_tol=0.01)


def test_the_summary_warns_on_the_w20(capsys):
    from psoba.scene import load_scene
    from validation.cli_text import scene_summary

    text = scene_summary(load_scene("paper"), Wind(turbulence=7, turbulence_wind_mps=10.0))
    warning = [r for r in text.splitlines() if r.startswith("warning ")]
    assert len(warning) == 1 and "W20 10 m/s in calm air" in warning[0]
    assert "warning" not in scene_summary(load_scene("paper"))


def test_dispersion_and_dossier_words_name_the_w20():
    from validation.dispersions_stats import conditions_words
    from validation.dossier_sections import wind_words

    c = {
        "wind_speed_mps": 6.0,
        "wind_from_deg": 270.0,
        "turbulence": 7,
        "turbulence_wind_mps": 10.0,
        "payload_kg": 1.0,
        "battery_soc": 0.9,
        "sensors": "standard",
    }
    assert "turbulence W20 10.0 m/s (between light and moderate)" in conditions_words(c)
    w = wind_words({"steady_mps": [6, 0, 0], "turbulence": 6, "turbulence_wind_mps": 10.0})
    assert "turbulence between light and moderate (W20 10 m/s at 20 ft, σ_w 1 m/s" in w
    assert "severe" not in w


# ----------------------------------------------------------------- the cruise and the vehicle


def _scene_file(tmp_path, cruise: float, vehicle: str = "") -> str:
    """A flat 300 m field, cruise ``cruise`` m/s, flown by ``vehicle`` (default: the F450)."""
    veh = f'[vehicle]\nmodel = "{vehicle}"\n' if vehicle else ""
    text = (
        'name = "flat"\n[terrain]\nextent = [300.0, 300.0]\ncell = 10.0\nbase = 0.0\n'
        f"[mission]\nstart = [20, 20, 20]\ngoal = [280, 280, 20]\ncruise_speed = {cruise}\n"
        "[airspace]\nmin_clearance = 5\n" + veh
    )
    path = tmp_path / "flat.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_a_cruise_above_the_vehicles_top_speed_is_refused(tmp_path):
    from flightsim.parts import scene_loadout
    from psoba.errors import InputError
    from psoba.scene import load_scene
    from validation.pipeline import run
    from validation.preflight import CRUISE_SHARE, require_cruise

    fast = load_scene(_scene_file(tmp_path, 16.0))
    with pytest.raises(InputError) as exc:
        require_cruise(fast, scene_loadout(fast))
    msg = str(exc.value)
    assert "\n" not in msg
    assert "cruise_speed = 16 m/s" in msg and "f450" in msg and "top speed of 15 m/s" in msg
    require_cruise(fast, scene_loadout(fast, "m300class"))  # 16 ≤ 23: flown
    # the top speed itself leaves the position loop nothing to catch up with: refused too
    with pytest.raises(InputError, match="cruise_speed = 15 m/s is too near the f450's top speed"):
        require_cruise(load_scene(_scene_file(tmp_path, 15.0)), scene_loadout(fast))
    most = 15.0 * CRUISE_SHARE  # 14.25 m/s: flown
    require_cruise(load_scene(_scene_file(tmp_path, most)), scene_loadout(fast))
    with pytest.raises(InputError, match=r"at most 14\.25 m/s"):
        require_cruise(load_scene(_scene_file(tmp_path, most + 0.01)), scene_loadout(fast))

    calls = []
    with pytest.raises(InputError, match="top speed"):
        run(fast, plan_progress=lambda *a: calls.append(a))
    assert calls == []  # refused before planning


def test_the_cli_refuses_the_cruise_with_exit_2(tmp_path, capsys):
    from validation.cli import main

    out = tmp_path / "out"
    scene = _scene_file(tmp_path, 20.0, "m300class")
    assert main(["--scene", scene, "--vehicle", "f450", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "20 m/s" in err and "f450" in err and "15 m/s" in err
    assert not (out / "report.json").exists()
    fast = _scene_file(tmp_path, 30.0, "m300class")
    assert main(["--scene", fast, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "30 m/s" in err and "m300class" in err and "23 m/s" in err
    argv = ["campaign", "--scene", fast, "--algorithms", "ba", "--runs", "1", "--fly"]
    assert main([*argv, "--out", str(tmp_path / "c")]) == 2
    assert "m300class's top speed of 23 m/s" in capsys.readouterr().err

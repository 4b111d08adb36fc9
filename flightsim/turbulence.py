"""Turbulence that knows the ground: the low-altitude Dryden model, and the mean wind's profile.

MIL-F-8785C (and MIL-HDBK-1797) below 1000 ft, with h the height above ground in feet and W20
the mean wind at 20 ft above ground:

    σ_w = 0.1·W20,   σ_u = σ_v = σ_w / (0.177 + 0.000823·h)^0.4
    L_w = h,         L_u = L_v = h / (0.177 + 0.000823·h)^1.2       (h held within 10–1000 ft)

u along the mean wind (horizontal), v across it, w vertical. The spectra are Dryden's, the
frozen field carried past the vehicle at its airspeed V (m/s, at least ``HOVER_FLOOR_MPS``: a
hovering vehicle in still air still meets new air, it does not sit in a frozen gust):

    u:    σ_u·√(2T_u) / (1 + T_u·s)                    T = L / V
    v, w: σ·√T·(1 + √3·T·s) / (1 + T·s)²

driven by unit white noise (seeded: ``default_rng(SeedSequence([seed, NOISE_KEY]))``, a stream of
its own, not the planner's ``default_rng(seed)`` of the same run seed): u as the exact discrete Markov process of its spectrum,
v and w through their two lags, each discretised exactly for a noise sample held over the step. The mean wind grows with height above ground by a power law,
W(h) = W_ref·(h / h_ref)^(1/7), from the scene's wind at ``REFERENCE_HEIGHT_M`` (10 m, the
standard height of a surface wind report), down to ``MIN_HEIGHT_M``.

The intensity is W20's alone. MIL-F-8785C (§3.7, atmospheric disturbances) names the low-altitude
turbulence by W20: light 15 kt (7.72 m/s), moderate 30 kt (15.43 m/s), severe 45 kt (23.15 m/s), as
MathWorks' Aerospace Blockset Dryden block, which implements it, states. A Milspec severity
(JSBSim's, 1–7: MIL-HDBK-1797's probability-of-exceedance curves of the high-altitude model) has
no part in it: the vehicle only turns this model on for one (``Quadcopter.set_turbulence``), and
the words printed for a flight are W20's (``validation.weather_text.turbulence_category``). W20 is
the mean wind at 20 ft, so the one consistent with a steady wind W_ref at 10 m is
W_ref·wind_factor(``H20_M``) ≈ 0.932·W_ref; the scene's default (10 m/s) is not derived from it
(docs/design.md, "Frames and units", its paragraph "Turbulence").
"""

from __future__ import annotations

import math

import numpy as np

FT = 0.3048
HOVER_FLOOR_MPS = 2.0
NOISE_KEY = 0x7B0D  # the turbulence's own stream of a seed (the planner's is default_rng(seed))
REFERENCE_HEIGHT_M = 10.0
MIN_HEIGHT_M = 1.0
SHEAR_EXPONENT = 1.0 / 7.0
H20_M = 20 * FT


def wind_factor(height_agl_m: float) -> float:
    """The mean wind at ``height_agl_m`` over the wind at the reference height (power law)."""
    h = max(height_agl_m, MIN_HEIGHT_M)
    return (h / REFERENCE_HEIGHT_M) ** SHEAR_EXPONENT


def dryden_params(height_agl_m: float, w20_mps: float) -> tuple[float, ...]:
    """(σ_u, σ_v, σ_w) m/s and (L_u, L_v, L_w) m of the low-altitude model."""
    h = min(max(height_agl_m / FT, 10.0), 1000.0)
    k = 0.177 + 0.000823 * h
    sw = 0.1 * w20_mps
    su = sw / k**0.4
    lu = h / k**1.2 * FT
    return su, su, sw, lu, lu, h * FT


class Dryden:
    """The three gust components, stepped every ``dt`` s (seeded)."""

    def __init__(self, seed: int, dt: float) -> None:
        self.dt = dt
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), NOISE_KEY]))
        self.x = [0.0] * 5  # u; v's two lags; w's two lags
        self._noise = iter(())

    def _n(self) -> float:
        try:
            return next(self._noise)
        except StopIteration:
            self._noise = iter(self.rng.standard_normal(3 * 4096).tolist())
            return next(self._noise)

    def step(self, height_agl_m: float, airspeed_mps: float, w20_mps: float):
        """(u, v, w) m/s after one step at this height, airspeed and wind at 20 ft."""
        su, sv, sw, lu, lv, lw = dryden_params(height_agl_m, w20_mps)
        v = max(airspeed_mps, HOVER_FLOOR_MPS)
        dt = self.dt
        scale = 1.0 / math.sqrt(dt)  # unit white noise held over the step
        x = self.x
        a = math.exp(-dt * v / lu)
        x[0] = a * x[0] + su * math.sqrt(1.0 - a * a) * self._n()  # exact: a Markov process
        out = [x[0]]
        for i, s, length in ((1, sv, lv), (3, sw, lw)):
            t = length / v
            a = math.exp(-dt / t)
            x[i] = a * x[i] + (1 - a) * s * math.sqrt(t) * scale * self._n()
            x[i + 1] = a * x[i + 1] + (1 - a) * x[i]
            out.append(math.sqrt(3.0) * x[i] + (1 - math.sqrt(3.0)) * x[i + 1])
        return out[0], out[1], out[2]

"""The constraints of a plan as one measure: obstacles grown by the vehicle's margin, and the
total violation of a flown curve (docs/model.md, "Constraint handling").

Two things live here:

- :class:`Obstacles`: the scene's buildings, no-fly zones and threat radii grown by a margin
  (the vehicle is not a point: its rotors reach beyond its centre), with the depth queries the
  cost evaluates on a whole population (``CostModel.spatial``). A box grows by the margin on
  every side and over its roof, a cylinder by the margin in radius and over its top, a cone into
  the similar cone whose side lies the margin further out at every height, a threat radius by
  the margin; a polygon prism's depth is the margin less its signed distance.
- :func:`measure`: the total violation of one path's flown curve, what a plan reports and what
  the repair (``psoba.repair``) pulls to zero. Per constraint, normalised and summed:

      spatial (terrain, ceiling, building, no_fly, threat)   ∫ δ ds / (L0·ℓ)
      pitch, turn                                           Σ_j max(0, α_j − α_max)/α_max · |a_j^h|/Δ
      segment                                               Σ_i max(0, l_min − l_i)/l_min

  on the dense curve: δ the depth of each sample in metres (below d_min, above the ceiling,
  within the margin of an obstacle), integrated by the trapezoid rule; α_j the pitch and the
  turn of each chord of the dense manoeuvre polyline (``psoba.manoeuvre``), weighted by its
  horizontal length in segments Δ; l_i Eq. 7's segments. Depths of 10⁻⁶ m and excesses of 10⁻⁶°
  or 10⁻⁶ m or less are no violation (the checks' tolerance). The total is 0 exactly when the
  curve keeps every limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from . import geometry
from .manoeuvre import CurveManoeuvres, pitch_angles, segment_lengths, windowed_turns
from .scene import Building, NoFlyZone, Scene, Threat

TOL = 1e-6  # m, deg: what counts as no violation (the checks' tolerance)
SPATIAL = ("terrain", "ceiling", "building", "no_fly", "threat")
MANOEUVRE = ("pitch", "turn", "segment")
CONSTRAINTS = SPATIAL + MANOEUVRE
LABELS = {
    "terrain": "terrain clearance",
    "ceiling": "height above ground under the ceiling",
    "service_ceiling": "altitude under the service ceiling (above sea level)",
    "building": "distance to buildings",
    "no_fly": "distance to no-fly zones",
    "threat": "distance to threat radii",
    "pitch": "path pitch (Eq. 6)",
    "turn": "path turn (Eq. 5)",
    "segment": "segment length (Eq. 7)",
}


def _grown_cone_top(z: NoFlyZone, m: float) -> float:
    if z.shape != "cone":
        return z.top_m + m
    return z.base_m + (z.top_m - z.base_m) * (z.radius_m + m) / z.radius_m


class Obstacles:
    """The scene's obstacles grown by ``margin_m`` (see the module docstring), with the depth
    queries of :class:`psoba.scene.Scene`: ``building_depth``, ``no_fly_depth``,
    ``threat_depth``."""

    def __init__(self, scene: Scene, margin_m: float) -> None:
        m = float(margin_m)
        self.margin_m = m
        self.grown = replace(
            scene,
            buildings=tuple(
                Building(b.center_m, (b.size_m[0] + 2 * m, b.size_m[1] + 2 * m, b.size_m[2]),
                         b.roof_m + m, b.name)
                for b in scene.buildings
            ),
            no_fly=tuple(
                NoFlyZone(z.center_m, z.radius_m + m, z.base_m, _grown_cone_top(z, m), z.shape,
                          z.name)
                for z in scene.no_fly
            ),
            threats=tuple(Threat(t.center_m, t.radius_m + m, t.factor, t.name)
                          for t in scene.threats),
            prisms=(),
        )  # fmt: skip
        self.building_prisms = scene.building_prisms
        self.no_fly_prisms = scene.no_fly_prisms

    def prism_depth(self, prisms, xyz: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out`` raised to the margin less the signed distance to ``prisms`` (where it is
        positive), evaluated only for points within the margin of the prisms' boxes."""
        if not len(prisms):
            return out
        p = np.asarray(xyz, dtype=np.float64)
        x, y, z = (p[..., k].reshape(-1) for k in range(3))  # no copy of contiguous planes
        m = self.margin_m
        x0, y0, x1, y1 = (np.array([pr.bounds[k] for pr in prisms.prisms]) for k in range(4))
        top = max(pr.top_m for pr in prisms.prisms)
        near = (x > x0.min() - m) & (x < x1.max() + m)
        near &= (y > y0.min() - m) & (y < y1.max() + m) & (z < top + m)
        idx = np.flatnonzero(near)
        if idx.size:
            o = out.reshape(-1)
            q = np.stack([x[idx], y[idx], z[idx]], axis=-1)
            o[idx] = np.maximum(o[idx], m - prisms.signed_distance(q))
        return out

    def building_depth(self, xyz: np.ndarray) -> np.ndarray:
        return self.prism_depth(self.building_prisms, xyz, self.grown.building_depth(xyz))

    def no_fly_depth(self, xyz: np.ndarray) -> np.ndarray:
        return self.prism_depth(self.no_fly_prisms, xyz, self.grown.no_fly_depth(xyz))

    def threat_depth(self, xyz: np.ndarray, distance=None) -> np.ndarray:
        return self.grown.threat_depth(xyz, distance)


@dataclass(frozen=True)
class Limits:
    """What a flown curve must keep: clearance ``d_min`` to ``ceiling`` above the terrain,
    ``margin_m`` from every obstacle, the manoeuvre limits of Eqs. 5–7 (the turn over
    ``spacing_m``, one segment Δ); ``L0`` the straight distance from take-off to landing."""

    d_min: float
    ceiling: float
    margin_m: float
    max_pitch_deg: float
    max_turn_deg: float
    min_segment_m: float
    spacing_m: float
    L0: float
    ceiling_amsl: float = math.inf  # above sea level: the vehicle's service ceiling

    @classmethod
    def of(cls, scene: Scene, cost_params, margin_m: float, spacing_m: float) -> Limits:
        s = np.asarray(scene.mission.takeoff_m, float)
        g = np.asarray(scene.mission.landing_m, float)
        return cls(
            scene.airspace.min_clearance_m,
            scene.airspace.ceiling_agl_m,
            float(margin_m),
            cost_params.max_pitch_deg,
            cost_params.max_turn_deg,
            cost_params.min_segment_m,
            float(spacing_m),
            float(np.linalg.norm(g - s)),
            scene.airspace.ceiling_amsl_m,
        )


@dataclass(frozen=True)
class Breach:
    """One constraint a curve breaks: its normalised ``amount`` (module docstring), the worst
    value met against its limit (``unit``), and where."""

    constraint: str
    amount: float
    worst: float
    limit: float
    unit: str
    where_m: tuple[float, float, float]

    def __str__(self) -> str:
        x, y, z = self.where_m
        op = ">" if self.constraint in ("ceiling", "service_ceiling", "pitch", "turn") else "<"
        return (
            f"{LABELS[self.constraint]} {self.worst:.2f} {self.unit} {op} {self.limit:g} "
            f"{self.unit} at ({x:.1f}, {y:.1f}, {z:.1f})"
        )


@dataclass(frozen=True)
class Measure:
    """The total violation of a curve (``total``), per constraint (``terms``), and each
    constraint it breaks (``breaches``, worst first by amount)."""

    total: float
    terms: dict[str, float]
    breaches: tuple[Breach, ...]

    @property
    def ok(self) -> bool:
        return not self.breaches

    def describe(self) -> str:
        return "; ".join(str(b) for b in self.breaches) if self.breaches else "within every limit"


def obstacle_distances(scene: Scene, pts: np.ndarray) -> dict[str, np.ndarray]:
    """Signed distances (K,) of points (K, 3) to each kind of obstacle the scene has."""
    out = {}
    if scene.buildings or len(scene.building_prisms):
        out["building"] = scene.building_distance(pts)
    if scene.no_fly or len(scene.no_fly_prisms):
        out["no_fly"] = scene.no_fly_distance(pts)
    if scene.threats:  # to the radius, not the source: inside it is negative
        out["threat"] = geometry.threats_signed_distance(scene.threats, pts)
    return out


def measure(scene: Scene, curve: np.ndarray, man: CurveManoeuvres, lim: Limits) -> Measure:
    """The total violation of a flown curve (K, 3) and its manoeuvres (module docstring)."""
    pts = np.asarray(curve, dtype=float)
    ell = lim.L0 / 100.0
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    w = np.zeros(len(pts))
    w[:-1] += 0.5 * seg
    w[1:] += 0.5 * seg
    h = scene.terrain.clearance(pts)
    spatial = {"terrain": (lim.d_min - h, h, lim.d_min, "m")}  # the breach names the clearance
    if math.isfinite(lim.ceiling):
        spatial["ceiling"] = (h - lim.ceiling, h, lim.ceiling, "m")
    if math.isfinite(lim.ceiling_amsl):
        z = pts[:, 2]
        spatial["service_ceiling"] = (z - lim.ceiling_amsl, z, lim.ceiling_amsl, "m")
    for kind, d in obstacle_distances(scene, pts).items():
        spatial[kind] = (lim.margin_m - d, d, lim.margin_m, "m")
    terms = dict.fromkeys(CONSTRAINTS, 0.0)
    breaches = []
    for kind, (depth, value, limit, unit) in spatial.items():
        bad = depth > TOL
        if bad.any():
            j = int(np.argmax(depth))
            terms[kind] = float(np.sum(w * np.where(bad, depth, 0.0)) / (lim.L0 * ell))
            breaches.append(Breach(kind, terms[kind], float(value[j]), limit, unit,
                                   tuple(float(v) for v in pts[j])))  # fmt: skip
    poly = man.polyline
    chord_h = np.hypot(*np.diff(poly[:, :2], axis=0).T) / lim.spacing_m
    mid = 0.5 * (poly[1:] + poly[:-1])
    for kind, angles, limit in (
        ("pitch", np.degrees(pitch_angles(poly)), lim.max_pitch_deg),
        ("turn", np.degrees(windowed_turns(poly, lim.spacing_m)), lim.max_turn_deg),
    ):
        bad = angles > limit + TOL
        if bad.any():
            j = int(np.argmax(angles))
            excess = np.where(bad, angles - limit, 0.0) / limit
            terms[kind] = float(np.sum(excess * chord_h)) + 1e-12  # > 0 on a chord of length 0
            breaches.append(Breach(kind, terms[kind], float(angles[j]), limit, "deg",
                                   tuple(float(v) for v in mid[j])))  # fmt: skip
    lengths = segment_lengths(man.node_points)
    bad = lengths < lim.min_segment_m - TOL
    if bad.any():
        j = int(np.argmin(lengths))
        terms["segment"] = float(np.sum(np.where(bad, lim.min_segment_m - lengths, 0.0)))
        terms["segment"] /= lim.min_segment_m
        breaches.append(Breach("segment", terms["segment"], float(lengths[j]),
                               lim.min_segment_m, "m",
                               tuple(float(v) for v in man.node_points[j + 1])))  # fmt: skip
    breaches.sort(key=lambda b: -b.amount)
    return Measure(float(sum(terms.values())), terms, tuple(breaches))

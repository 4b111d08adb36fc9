"""Would a compiled kernel pay? The manoeuvre term's screening, numpy against numba.

The planner's cost spends the largest share of its time in ``psoba.manoeuvre.chord_excess`` (the
pitch of every chord of the flown curve, the turn of every fourth pair). This script compiles the
same arithmetic with numba (not a dependency: ``pip install numba`` to run it) and times, in one
process on this machine, on the chord vectors of the largest population one ``paper`` PSOBA plan
evaluates:
- numba's import and its first call (the compilation, paid in every fresh process without a cache);
- the whole population at once (PSOBA's batched call) and one path (how NiaPy calls the cost),
  per path, numpy against numba;
- the largest difference between the two (the compiled sums run in another order: not bit for
  bit the same).

    python benchmarks/compiled_kernel.py
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np


def kernel(njit):
    @njit(cache=False)
    def chord_excess(v, k_end, k_seg, theta_max, tan2, phi_max, cos_phi, min_seg, r, c, turns):
        pop, n = v.shape[1], v.shape[2]
        out = np.zeros(pop)
        for p in range(pop):
            chords = 0.0
            for j in range(k_end):
                dx, dy, dz = v[0, p, j], v[1, p, j], v[2, p, j]
                hh = dx * dx + dy * dy
                if dz * dz > hh * tan2:
                    chords += (math.atan2(abs(dz), math.sqrt(hh)) - theta_max) / theta_max
            ends = 0.0
            for j in range(k_end, k_seg):
                dx, dy, dz = v[0, p, j], v[1, p, j], v[2, p, j]
                hh = dx * dx + dy * dy
                if dz * dz > hh * tan2:
                    ends += (math.atan2(abs(dz), math.sqrt(hh)) - theta_max) / theta_max
            excess = chords + ends
            if turns and k_end > r:
                st = max(1, r // 4)
                turn = 0.0
                for a in range(0, k_end - r, st):
                    b = a + r
                    ax, ay, bx, by = v[0, p, a], v[1, p, a], v[0, p, b], v[1, p, b]
                    dot = ax * bx + ay * by
                    if dot < math.sqrt((ax * ax + ay * ay) * (bx * bx + by * by)) * cos_phi:
                        turn += (math.atan2(abs(ax * by - ay * bx), dot) - phi_max) / phi_max
                excess += st * turn
            short = 0.0
            for j in range(k_seg, n):
                s = min_seg - math.sqrt(v[0, p, j] ** 2 + v[1, p, j] ** 2 + v[2, p, j] ** 2)
                short += s if s > 0.0 else 0.0
            out[p] = c * excess + short / min_seg
        return out

    return chord_excess


def per_call(f, n: int) -> float:
    t = time.process_time()
    for _ in range(n):
        f()
    return (time.process_time() - t) / n


def main() -> None:
    t = time.perf_counter()
    try:
        from numba import __version__, njit
    except ImportError:
        raise SystemExit("numba is not installed here: pip install numba") from None
    t_import = time.perf_counter() - t

    import psoba.cost as pc
    from psoba import manoeuvre
    from psoba.planner import plan
    from psoba.scene import load_scene

    seen = {}
    real = pc.CostModel.manoeuvre_excess

    def spy(self, paths, ws=pc.FRESH):
        if len(paths) > len(seen.get("paths", ())):
            seen.update(model=self, paths=np.array(paths))
        return real(self, paths, ws)

    pc.CostModel.manoeuvre_excess = spy
    plan(load_scene("paper"), "psoba", rng=0)
    pc.CostModel.manoeuvre_excess = real
    cm, paths = seen["model"], seen["paths"]
    pr, (pop, n_ctrl) = cm.params, paths.shape[:2]
    c, r = 1.0 / cm.per_span, cm.per_span
    a3 = np.ascontiguousarray(paths.transpose(2, 0, 1)).reshape(3 * pop, n_ctrl)
    v = (a3 @ cm._man_op).reshape(3, pop, -1)
    k_end, k_seg = cm._man_split
    th, ph = math.radians(pr.max_pitch_deg), math.radians(pr.max_turn_deg)
    args = (th, math.tan(th) ** 2, ph, math.cos(ph), pr.min_segment_m, r, c, pr.max_turn_deg < 180)
    compiled = kernel(njit)
    t = time.perf_counter()
    got = compiled(v, k_end, k_seg, *args)
    t_compile = time.perf_counter() - t
    want = manoeuvre.chord_excess(v, k_end, k_seg, pr, r, c)
    load = os.getloadavg()[0]
    print(
        f"numba {__version__} on {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, load {load:.2f}"
    )
    print(f"  import {t_import:.2f} s, first call (compiling) {t_compile:.2f} s")
    print(
        f"  largest difference {np.abs(got - want).max():.2e} "
        f"({'bit for bit' if np.array_equal(got, want) else 'not bit for bit'})"
    )
    one = np.ascontiguousarray(v[:, :1, :])
    for name, vv, n in (("population", v, 30), ("one path", one, 300)):
        t_np = per_call(lambda vv=vv: manoeuvre.chord_excess(vv, k_end, k_seg, pr, r, c), n)
        t_nb = per_call(lambda vv=vv: compiled(vv, k_end, k_seg, *args), n)
        k = vv.shape[1]
        print(
            f"  {name} ({k} path(s), {v.shape[2]} vectors each): numpy {1e6 * t_np / k:6.2f} µs, "
            f"numba {1e6 * t_nb / k:6.2f} µs a path ({t_np / t_nb:4.1f}× faster)"
        )


if __name__ == "__main__":
    main()

"""The cost's work arrays (psoba/workspace.py): reused, never leaked into results."""

from __future__ import annotations

import threading

import numpy as np

from psoba.cost import CostModel
from psoba.encoding import Encoding
from psoba.scene import load_scene
from psoba.workspace import FRESH, Workspace


def test_a_name_keeps_its_buffer_while_the_request_fits():
    ws = Workspace()
    a = ws.get("x", (10, 3))
    b = ws.get("x", (4, 5))  # fits in the first buffer: the same memory
    assert b.flags.c_contiguous and b.shape == (4, 5)
    assert np.shares_memory(a, b)
    c = ws.get("x", (40, 3))  # does not fit: a new buffer
    assert not np.shares_memory(a, c)
    assert ws.get("x", (4,), np.bool_).dtype == np.bool_  # another type, another buffer
    assert not np.shares_memory(FRESH.get("x", (3,)), FRESH.get("x", (3,)))


def _paths(scene, n, seed):
    enc = Encoding(scene, 12)
    return enc.decode(np.random.default_rng(seed).random((n, enc.dim)))


def test_results_are_not_work_arrays_and_batches_of_any_size_agree():
    scene = load_scene("paper")
    model = CostModel(scene, 12, obstacle_margin_m=1.0)
    a, b = _paths(scene, 7, 1), _paths(scene, 11, 2)
    first = model.terms(a, violation=True)
    kept = {k: v.copy() for k, v in first.items()}
    model.terms(b, violation=True)  # reuses (and overwrites) the work arrays
    for k, v in first.items():
        assert np.array_equal(v, kept[k]), k
    again = model.terms(a, violation=True)
    fresh = CostModel(scene, 12, obstacle_margin_m=1.0).terms(a, violation=True)
    for k in kept:
        assert np.array_equal(again[k], kept[k]) and np.array_equal(fresh[k], kept[k]), k
    # a path's cost does not depend on the batch it is evaluated in
    single = np.array([model(p[None])[0] for p in b])
    assert np.allclose(single, model(b), rtol=1e-12, atol=0.0)


def test_threads_do_not_share_work_arrays():
    scene = load_scene("paper")
    model = CostModel(scene, 12)
    batches = [_paths(scene, 9, s) for s in range(4)]
    want = [model(p) for p in batches]
    got: dict[int, list[np.ndarray]] = {}

    def work(i: int) -> None:
        got[i] = [model(batches[i]) for _ in range(20)]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(4):
        assert all(np.array_equal(g, want[i]) for g in got[i])


def test_a_workspace_keeps_every_buffer_of_a_scene_with_many_threats():
    # one name per threat: a hundred threats must not make every evaluation allocate afresh
    from psoba.geometry import threat_distances
    from psoba.scene import Threat

    threats = [Threat(center_m=(float(k), 0.0, 10.0), radius_m=1.0, factor=1.0) for k in range(100)]
    ws = Workspace()
    xyz = np.random.default_rng(0).random((5, 20, 3))
    first = threat_distances(threats, xyz, ws)
    again = threat_distances(threats, xyz + 1.0, ws)
    assert all(np.shares_memory(a, b) for a, b in zip(first, again, strict=True))
    fresh = threat_distances(threats, xyz + 1.0)
    assert all(np.array_equal(a, b) for a, b in zip(again, fresh, strict=True))

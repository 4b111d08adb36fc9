"""Work arrays reused from one evaluation of the cost to the next.

The cost of a population is a few dozen array operations on arrays of (pop, samples) elements,
each a few hundred kilobytes. Allocating them afresh on every evaluation costs more than the
arithmetic wherever the C allocator hands such blocks back to the system at once (glibc does
when ``MALLOC_TRIM_THRESHOLD_`` is set, as Dask's nanny sets it for its workers: every array is
then a fresh mapping whose pages fault in on first write). A :class:`Workspace` keeps one array
per name and hands it out again while the shape is unchanged, so that an evaluation writes into
the memory of the previous one (``out=`` everywhere); results given back to callers are never
work arrays.
"""

from __future__ import annotations

import math
import threading

import numpy as np


class Workspace:
    """Named work arrays: each name keeps one buffer, of which a request gets the leading part
    (a contiguous array of the asked shape, laid out as a fresh one); the buffer grows when a
    request does not fit. Batches of varying size (PSOBA's local-search points) reuse it too.

    The names are the cost's own, a fixed set, and one per threat of the scene (``thr_K``): what a
    workspace holds is one set of the arrays ``psoba.planner.working_memory`` counts, which a
    plan's ``MEMORY_BUDGET`` bounds; nothing is dropped while the scene's cost lives.

    ``keep=False`` gives a workspace that allocates afresh on every request: the same code on
    arrays no later call overwrites (for results handed to callers).
    """

    __slots__ = ("_arrays", "keep")

    def __init__(self, keep: bool = True) -> None:
        self._arrays: dict[tuple[str, np.dtype], np.ndarray] = {}
        self.keep = keep

    def get(self, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        """An uninitialised C-contiguous array of ``shape``, in the buffer of ``name``."""
        if not self.keep:
            return np.empty(shape, dtype)
        size = math.prod(shape)
        key = (name, dtype)
        buf = self._arrays.get(key)
        if buf is None or buf.size < size:
            # a quarter to spare: a batch a little larger than the last does not reallocate
            buf = self._arrays[key] = np.empty(size + size // 4, dtype)
        return buf[:size].reshape(shape)


FRESH = Workspace(keep=False)


class PerThread:
    """One :class:`Workspace` per thread (an object evaluated from several threads must not
    share its work arrays); not pickled (a copy starts empty)."""

    def __init__(self) -> None:
        self._by_thread: dict[int, Workspace] = {}

    def get(self) -> Workspace:
        ident = threading.get_ident()
        ws = self._by_thread.get(ident)
        if ws is None:
            if len(self._by_thread) > 16:  # threads come and go: forget the old ones
                self._by_thread.clear()
            ws = self._by_thread[ident] = Workspace()
        return ws

    def __getstate__(self) -> dict:
        return {}

    def __setstate__(self, state: dict) -> None:
        self._by_thread = {}

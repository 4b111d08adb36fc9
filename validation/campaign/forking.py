"""Forking a pool's workers without losing a signal.

While a process pool forks its workers (a local ``ProcessPoolExecutor`` forks them all on the
first submit), a Python signal handler that raises could run inside the fork's own hooks
(``os.register_at_fork``: logging's lock), which swallow exceptions: Ctrl-C would be lost and the
command would go on. :func:`signals_noted` notes a signal there and raises it on leaving (unless
an earlier signal of the command is being handled: validation.process.note_signal).
"""

from __future__ import annotations

import contextlib
import signal
import threading


@contextlib.contextmanager
def signals_noted():
    """While a pool forks its workers, a signal is noted and raised on leaving: raised at once,
    it could land in the fork's hooks, which swallow exceptions, and be lost."""
    from ..process import HANDLED, Interrupted, note_signal

    got: list[int] = []
    main = threading.current_thread() is threading.main_thread()
    previous = {s: signal.getsignal(s) for s in HANDLED if main}
    previous = {s: old for s, old in previous.items() if callable(old)}  # ours, which raise
    for s in previous:
        signal.signal(s, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
    if got and note_signal(got[0]):  # one that follows an earlier signal is only noted
        raise Interrupted(got[0])

"""How the commands behave as processes: signals, the standard streams, exit statuses.

Signals
    While a command runs, SIGINT, SIGTERM and SIGHUP (what Ctrl-C, ``timeout``, ``docker stop``,
    CI cancellation and a closed terminal send) raise :class:`Interrupted` in the main thread, a
    ``KeyboardInterrupt`` that carries the signal: every path that handles Ctrl-C handles them
    all alike, and the command exits 128 + the signal's number (130, 143, 129). A signal that
    whoever started the command ignores (``nohup`` ignores SIGHUP) stays ignored.
    :func:`deferred_signals` holds them back while outputs are moved into place, so that a run
    is either wholly in place or not at all. A signal whose exception was lost (raised inside a
    finaliser, which Python only prints) is still noted: :func:`raise_if_signalled` raises it.
    Only the first signal raises: any that follow it (Ctrl-C pressed twice, a CI runner that
    signals the process group and then the process) are noted and nothing more, so that the
    clean-up after the first runs to its end and the command exits 128 + the first's number.

Streams
    Standard output is the summary for people; the run's results are its files and exit status.
    A closed pipe (``validate … | head -1``) silences the rest of the summary and the command
    exits with the run's status; any other failure to write it (a full device) does the same and
    says so in one line on standard error. Where a stream cannot encode a character (``≥`` under
    ``PYTHONIOENCODING=ascii`` or ``cp1252``) it is written in ASCII (``>=``, ``deg``, …).
"""

from __future__ import annotations

import codecs
import contextlib
import errno
import os
import signal
import sys
import threading
import unicodedata
from collections.abc import Callable, Iterator
from typing import NoReturn

HANDLED = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


class Interrupted(KeyboardInterrupt):
    """A signal asked the command to stop: SIGINT, SIGTERM or SIGHUP (``signum``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


def interrupt_status(exc: BaseException) -> int:
    """The exit status of a command stopped by ``exc``: 128 + the signal (130 for Ctrl-C)."""
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


def interrupt_words(exc: BaseException) -> str:
    """``interrupted`` for Ctrl-C, ``terminated (SIGTERM)`` or ``hung up (SIGHUP)`` otherwise."""
    signum = int(getattr(exc, "signum", signal.SIGINT))
    if signum == signal.SIGINT:
        return "interrupted"
    verb = "hung up" if signum == getattr(signal, "SIGHUP", None) else "terminated"
    return f"{verb} ({signal.Signals(signum).name})"


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


_received: list[int] = []  # the signals signals_raise's handler was called for, this command
_raising: list[bool] = []  # inside signals_raise (its handler installed)
_process: list[bool] = []  # the command is the process's (run_command): exiting after a signal


def run_command(main: Callable[[], int]) -> NoReturn:
    """Exit the process with ``main()``'s status. A command stopped by a signal exits 128 + its
    number: once the command has handled a first signal, or has ended, any that follow, until the
    process has exited, are ignored (not the system's default action, which would kill it on the way
    out, nor Python's, whose ``KeyboardInterrupt`` would be a traceback)."""
    _process.append(True)
    try:
        code = main()
    except KeyboardInterrupt as exc:  # a first signal in the instant the command was leaving
        with contextlib.suppress(Exception):
            print(
                f"validate: {interrupt_words(exc)} as it exited; what it wrote stands",
                file=sys.stderr,
            )
        code = interrupt_status(exc)
    sys.exit(code)


def note_signal(signum: int) -> bool:
    """Note a signal that came; True if it is to be raised: the first of the command's, or any
    outside :func:`signals_raise`. One that follows a first is noted only: the first's
    clean-up is under way."""
    if not _raising:
        return True
    first = not _received
    _received.append(int(signum))
    return first


def raise_if_signalled() -> None:
    """Raise :class:`Interrupted` if a signal came whose exception was lost: raised inside a
    finaliser (``__del__``) or a callback that swallows exceptions, it never reached the command."""
    if _received:
        raise Interrupted(_received[0])


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """While inside, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted`; restored after.
    Each is also noted, for :func:`raise_if_signalled`; only the first raises (:func:`note_signal`)."""
    if not _in_main_thread():
        yield
        return

    def handler(signum, frame):
        if note_signal(signum):
            raise Interrupted(signum)

    _received.clear()
    _raising.append(True)
    previous = {}
    try:
        for s in HANDLED:
            old = signal.getsignal(s)
            if old == signal.SIG_IGN:
                continue
            previous[s] = old
            signal.signal(s, handler)
        yield
    finally:
        # the process's command is over and the process exits now: a signal from here on,
        # after its outputs and status are settled, is ignored (the default's traceback or
        # silent death would say nothing of a run that completed)
        stopping = _process and len(_raising) == 1
        for s, old in previous.items():
            signal.signal(
                s, signal.SIG_IGN if stopping else old if old is not None else signal.SIG_DFL
            )
        _raising.pop()
        if not _raising:
            _received.clear()


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back while inside; one that came is raised on leaving,
    as :class:`Interrupted`, once everything inside is done.

    A signal whose handler is Python's (:func:`signals_raise`'s) is only noted inside: the
    handler runs in place of it, also for a signal that had already reached the process and
    whose handler was about to run. Those left to the system's default action are blocked
    (``pthread_sigmask``) and act on leaving. A signal that follows an earlier one of the
    command (whose clean-up this is) is noted, not raised."""
    if not _in_main_thread():
        yield
        return
    got: list[int] = []
    previous = {}
    blocked = None
    try:
        for s in HANDLED:
            old = signal.getsignal(s)
            if callable(old):
                previous[s] = old
                signal.signal(s, lambda signum, frame: got.append(signum))
        rest = [s for s in HANDLED if s not in previous]
        if rest and hasattr(signal, "pthread_sigmask"):
            blocked = signal.pthread_sigmask(signal.SIG_BLOCK, rest)
        yield
    finally:
        if blocked is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        for s, old in previous.items():
            signal.signal(s, old)
    if got and note_signal(got[0]):  # one that follows an earlier signal is only noted
        raise Interrupted(got[0])


# ------------------------------------------------------------------ streams
ASCII = {
    "≥": ">=",
    "≤": "<=",
    "≠": "!=",
    "≈": "~",
    "±": "+/-",
    "°": " deg",
    "×": "x",
    "·": "*",
    "−": "-",
    "–": "-",
    "—": "--",
    "…": "...",
    "→": "->",
    "←": "<-",
    "‘": "'",
    "’": "'",
    "“": '"',
    "”": '"',
    "µ": "u",
    "²": "^2",
    "³": "^3",
    "⁻": "^-",
    "¹": "1",
    "‰": " per mille",
    "\u00a0": " ",
    "\u202f": " ",
    "ψ": "psi",
    "θ": "theta",
    "φ": "phi",
    "σ": "sigma",
    "Δ": "delta",
}
ERRORS = "validate-ascii"


def to_ascii(text: str) -> str:
    """``text`` in ASCII: the table above, then accents dropped, then ``?``."""
    out = []
    for ch in text:
        if ch.isascii():
            out.append(ch)
        elif ch in ASCII:
            out.append(ASCII[ch])
        else:
            bare = "".join(
                c for c in unicodedata.normalize("NFKD", ch) if c.isascii() and c.isprintable()
            )
            out.append(bare or "?")
    return "".join(out)


def _ascii_errors(exc: UnicodeError) -> tuple[str, int]:
    if not isinstance(exc, UnicodeEncodeError):
        raise exc
    return to_ascii(exc.object[exc.start : exc.end]), exc.end


codecs.register_error(ERRORS, _ascii_errors)


class GuardedStream:
    """A text stream whose failures end its output instead of the command.

    A write that fails marks the stream dead (``error`` holds why); its file descriptor is then
    pointed at the null device, so that nothing written before and still buffered fails again
    when the interpreter exits. Other attributes are the stream's own.
    """

    def __init__(self, stream) -> None:
        self._stream = stream
        # a stream the command was started without (``>&-``) is a closed one
        self.error: OSError | None = (
            None if stream is not None else BrokenPipeError(errno.EPIPE, "closed")
        )
        self._errors = None
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(Exception):
                self._errors = stream.errors
                reconfigure(errors=ERRORS)

    def restore(self) -> None:
        if self._errors is not None:
            with contextlib.suppress(Exception):
                self._stream.reconfigure(errors=self._errors)

    def _fail(self, exc: OSError | ValueError) -> None:
        # ValueError: the stream was closed under us
        self.error = exc if isinstance(exc, OSError) else OSError(errno.EBADF, str(exc))
        with contextlib.suppress(Exception):
            fd = self._stream.fileno()
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, fd)
            os.close(null)

    def write(self, text: str) -> int:
        if self.error is None:
            try:
                return self._stream.write(text)
            except (OSError, ValueError) as exc:
                self._fail(exc)
        return len(text)

    def flush(self) -> None:
        if self.error is None:
            try:
                self._stream.flush()
            except (OSError, ValueError) as exc:
                self._fail(exc)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


@contextlib.contextmanager
def guarded_streams(prog: str) -> Iterator[None]:
    """Standard output and error as :class:`GuardedStream` while inside; restored after.

    On leaving, output is flushed; if it could not be written for another reason than a closed
    pipe, one line on standard error says so.
    """
    out, err = GuardedStream(sys.stdout), GuardedStream(sys.stderr)
    sys.stdout, sys.stderr = out, err
    try:
        yield
    finally:
        out.flush()
        sys.stdout, sys.stderr = out._stream, err._stream
        failed = out.error
        if failed is not None and failed.errno != errno.EPIPE:
            err.write(
                f"{prog}: warning: the summary could not be written to standard output "
                f"({failed.strerror or type(failed).__name__}); the exit status is the run's\n"
            )
        err.flush()
        out.restore()
        err.restore()

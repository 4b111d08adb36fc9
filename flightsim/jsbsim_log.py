"""JSBSim's console output routed through a logger of ours (``flightsim.vehicle``): nothing reaches
the terminal unless ``verbose`` is set."""

from __future__ import annotations

import jsbsim


class _Log(jsbsim.FGLogger):
    """Collects JSBSim's log records; prints them only when asked."""

    def __init__(self, verbose: bool = False) -> None:
        super().__init__()
        self.verbose = verbose
        self.records: list[str] = []
        self._buf: list[str] = []

    def set_level(self, level) -> None:
        self._buf = []

    def file_location(self, filename, line) -> None:
        pass

    def message(self, text) -> None:
        self._buf.append(str(text))

    def format(self, fmt) -> None:
        pass

    def flush(self) -> None:
        text = "".join(self._buf).strip()
        self._buf = []
        if text:
            self.records.append(text)
            if self.verbose:
                print(f"[jsbsim] {text}")


_LOGGER: _Log | None = None


def _logger(verbose: bool) -> _Log:
    global _LOGGER
    if _LOGGER is None:
        _LOGGER = _Log(verbose)
        jsbsim.set_logger(_LOGGER)
    _LOGGER.verbose = verbose
    return _LOGGER

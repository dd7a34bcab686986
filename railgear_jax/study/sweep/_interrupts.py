"""SIGINT/SIGTERM during a sweep: raised between chunks, held while a chunk is written."""

from __future__ import annotations

import contextlib
import signal as _signal
import threading


class SweepInterrupted(KeyboardInterrupt):
    """Raised by run_sweep on SIGINT/SIGTERM; `signum` is the signal."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by signal {signum}")
        self.signum = signum


class _Interrupts:
    """SIGINT/SIGTERM raise SweepInterrupted, but never inside a `critical()` section: a
    signal that arrives while a chunk is written is held until the file is whole."""

    def __init__(self):
        self.pending, self.depth, self.previous = None, 0, {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.previous = {sig: _signal.signal(sig, self._handler) for sig in (_signal.SIGINT, _signal.SIGTERM)}
        return self

    def __exit__(self, *exc):
        for sig, h in self.previous.items():
            _signal.signal(sig, h)

    def _handler(self, signum, frame):
        if self.depth > 0:
            self.pending = signum
        else:
            raise SweepInterrupted(signum)

    @contextlib.contextmanager
    def critical(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
        if self.depth == 0 and self.pending is not None:
            signum, self.pending = self.pending, None
            raise SweepInterrupted(signum)

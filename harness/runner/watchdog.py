"""A wall-clock limit on one agent call (``--step-timeout``).

In a process's main thread (the runner's workers and Ray tasks) the limit is a
``SIGALRM`` timer (``signal.setitimer``): when it fires, :class:`StepTimeout` is raised
inside the agent's code, wherever it is blocked in Python (a loop, ``time.sleep``, a
lock wait). :class:`StepTimeout` derives from ``BaseException``, so an agent's
``except Exception`` does not swallow it. A call that returns after the limit (say it
was stuck in C code that never yields) is a timeout too, judged by the elapsed time.

Off the main thread signals are unavailable; there the call runs to its end and only the
elapsed-time check applies. The pool's silence limit (``harness.runner.pool``) is the
last resort for a call that never returns.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


class StepTimeout(BaseException):  # noqa: N818 - the name reads as the event
    """An agent call ran past the step timeout."""


class Watchdog:
    """Runs callables under a wall-clock limit.

    Args:
        timeout_s: the limit per call, s (> 0).
    """

    def __init__(self, timeout_s: float):
        if not timeout_s > 0:
            raise ValueError(f"step timeout must be > 0 s, got {timeout_s}")
        self.timeout_s = float(timeout_s)
        self.last_elapsed_s = 0.0
        self.total_s = 0.0
        self.max_s = 0.0
        self.calls = 0

    @staticmethod
    def _can_signal() -> bool:
        return (threading.current_thread() is threading.main_thread()
                and hasattr(signal, "setitimer"))

    def _on_alarm(self, signum: int, frame: Any) -> None:
        raise StepTimeout(f"agent call exceeded {self.timeout_s:g} s of wall time")

    def call(self, fn: Callable[..., T], *args: Any) -> T:
        """Return ``fn(*args)``, or raise :class:`StepTimeout` past the limit.

        The call's wall time is kept in :attr:`last_elapsed_s` (also when it raises),
        with running :attr:`total_s`, :attr:`max_s` and :attr:`calls`.
        """
        use_signal = self._can_signal()
        previous = None
        if use_signal:
            previous = signal.signal(signal.SIGALRM, self._on_alarm)
            signal.setitimer(signal.ITIMER_REAL, self.timeout_s)
        start = time.perf_counter()
        try:
            result = fn(*args)
        finally:
            if use_signal:
                signal.setitimer(signal.ITIMER_REAL, 0.0)
                signal.signal(signal.SIGALRM, previous)
            self._record(time.perf_counter() - start)
        if self.last_elapsed_s > self.timeout_s:
            raise StepTimeout(f"agent call took {self.last_elapsed_s:.3f} s, over the "
                              f"{self.timeout_s:g} s step timeout")
        return result

    def _record(self, elapsed: float) -> None:
        self.last_elapsed_s = elapsed
        self.total_s += elapsed
        self.max_s = max(self.max_s, elapsed)
        self.calls += 1

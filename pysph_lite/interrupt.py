"""Ctrl-C or SIGTERM during a run: stop at the next step boundary, the same way on every
path.

A SIGINT that arrives while compiled (numba) code runs turns into a
``SystemError`` (the dispatcher returns with the exception set) instead of a
``KeyboardInterrupt``, and the run's summary would be left as "running".
While a run steps, :class:`StepInterrupt` replaces Python's SIGINT handler by
one that only records the request; its step observer then raises
``KeyboardInterrupt`` after the step in progress, in plain Python, so that
the run stops with its state at a step boundary on both paths, where a run
that writes checkpoints writes one more. A second Ctrl-C interrupts at once.
The previous handler is restored afterwards.

SIGTERM, which batch schedulers and ``kill`` send, is taken the same way when
its handler is the default (which would end the process with nothing written):
the run stops after the step and records ``interrupted``. A job started in
the background of a non-interactive shell inherits SIGINT ignored, so for it
SIGTERM is the way to stop a run cleanly.
"""

from __future__ import annotations

import signal
import sys
import threading
from types import FrameType, TracebackType
from typing import Any

import attrs

#: The signals taken, each with the handler it must have for the run to take it over.
_DEFAULTS: dict[int, Any] = {signal.SIGINT: signal.default_int_handler,
                             signal.SIGTERM: signal.SIG_DFL}


class StepStop(KeyboardInterrupt):
    """The stop a Ctrl-C or SIGTERM asked for, raised after a whole step: the state is at
    a step boundary, so a checkpoint of it continues the run exactly."""


@attrs.define(eq=False)
class StepInterrupt:
    """Context manager and step observer: Ctrl-C or SIGTERM stops the run at the next step
    boundary.

    Installs its handler only in the main thread and only over the default
    handlers (Python's for SIGINT, the system's for SIGTERM): an application's
    own handler, or an ignored signal, is left alone, and for that signal the
    observer then does nothing.
    """

    #: Whether a Ctrl-C or SIGTERM has been received since the context was entered.
    requested: bool = False
    #: Print a line saying the run will stop after the current step.
    notify: bool = True
    #: The handlers replaced, by signal, restored on exit.
    _previous: dict[int, Any] = attrs.field(factory=dict, init=False, repr=False)

    def __enter__(self) -> StepInterrupt:
        self.requested = False
        if threading.current_thread() is threading.main_thread():
            for signum, default in _DEFAULTS.items():
                if signal.getsignal(signum) is default:
                    self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        if self.notify:
            what = ("stopping after this step (Ctrl-C again to stop at once)"
                    if signum == signal.SIGINT else
                    "SIGTERM received, stopping after this step (send it again to stop at once)")
            print(f"\npysph-lite: {what}", file=sys.stderr, flush=True)

    def __call__(self, sim: Any) -> None:
        """Step observer: raise :class:`StepStop` (a ``KeyboardInterrupt``) if a Ctrl-C or
        SIGTERM came during the step."""
        if self.requested:
            raise StepStop


def is_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is a ``KeyboardInterrupt``, or the ``SystemError`` a Ctrl-C inside
    compiled code turns into (a second Ctrl-C may still land there)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        if not isinstance(exc, SystemError):
            return False
        exc = exc.__cause__ or exc.__context__
    return False


__all__ = ["StepInterrupt", "StepStop", "is_interrupt"]

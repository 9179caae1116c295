"""Ctrl-C during native solves: CasADi catches the KeyboardInterrupt, stops IPOPT and returns.

CasADi polls Python's signal handlers during an IPOPT solve; when the handler raises
``KeyboardInterrupt`` it ends the solve (status ``NonIpopt_Exception_Thrown``) and returns as
if the solve had merely failed, so a multi-start search goes on to its next start and a command
runs to its end.  :func:`interruptible` wraps a native call: it notes every SIGINT that arrives
during the call and raises ``KeyboardInterrupt`` when the call returns, so the interrupt reaches
the caller (the command line turns it into exit status 130, with no output written).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["interruptible"]


@contextmanager
def interruptible() -> Iterator[None]:
    """Run the body so that a Ctrl-C arriving during it is raised when it ends.

    Outside the main thread, or when SIGINT is ignored or not handled by Python, the body runs
    unchanged (signal handlers can only be set from the main thread).
    """
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield
        return
    hits: list[int] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        hits.append(signum)
        previous(signum, frame)  # type: ignore[operator]  # Python's own raises KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if hits:
        raise KeyboardInterrupt

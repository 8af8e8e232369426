"""Ctrl-C and SIGTERM that stop a run even while IPOPT is solving.

A signal that arrives during a solve never reaches Python as an exception: IPOPT's own SIGINT
handler turns it into the status ``User_Requested_Stop``, and CasADi turns a Python handler's
exception into ``NonIpopt_Exception_Thrown``; either way the solve returns and the run would go
on. ``install`` makes both signals set a flag as well as raise, and ``raise_if_requested``,
called after every solve, raises the interrupt that the solver swallowed.
"""

from __future__ import annotations

import _thread
import signal
import threading

SWALLOWED_BY_IPOPT = "User_Requested_Stop"
_requested = threading.Event()


def _handler(_signum: int, _frame: object) -> None:
    if _requested.is_set():  # the run is already stopping: a second signal must not break that
        return
    _requested.set()
    raise KeyboardInterrupt


def install() -> None:
    """Let SIGINT and SIGTERM stop this process's run (call from the main thread)."""
    _requested.clear()
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)


def raise_if_requested(status: str = "") -> None:
    """Raise KeyboardInterrupt if a stop was requested, or a solve returned IPOPT's status for
    a Ctrl-C it caught itself; in that case, on a thread other than the main one, the main
    thread is interrupted too (the signal was meant for it)."""
    if status == SWALLOWED_BY_IPOPT:
        if threading.current_thread() is not threading.main_thread():
            _thread.interrupt_main()
        raise KeyboardInterrupt
    if _requested.is_set():
        raise KeyboardInterrupt

"""Ctrl-C through native solvers: an interrupt that a C++ library swallows is raised again.

CasADi checks for pending Python signals while IPOPT iterates; a SIGINT then becomes an
exception inside CasADi, IPOPT stops with ``NonIpopt_Exception_Thrown``, and the Python
``KeyboardInterrupt`` is lost: the interrupted solve would look like an ordinary solver failure
and the run would carry on with its fallback law. `call_interruptibly` notes a SIGINT that
arrives during the call without disturbing it (the solve completes, in milliseconds for an MPC
step, and CasADi prints no warning) and raises ``KeyboardInterrupt`` once the call returns. Use
it for calls that are short; a long call is interrupted only when it ends.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any

__all__ = ["call_interruptibly"]


def call_interruptibly(fn: Callable[..., Any], *args, **kwargs) -> Any:
    """``fn(*args, **kwargs)``, then ``KeyboardInterrupt`` if a SIGINT arrived meanwhile.

    Only the main thread receives signals; elsewhere (a Dask worker's task thread) `fn` runs as
    it is. Where SIGINT is ignored (a sweep worker, whose parent decides), it stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        return fn(*args, **kwargs)
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN or previous is None:
        return fn(*args, **kwargs)
    arrived = []

    def note(signum, frame):
        arrived.append(signum)

    signal.signal(signal.SIGINT, note)
    try:
        out = fn(*args, **kwargs)
    finally:
        signal.signal(signal.SIGINT, previous)
    if arrived:
        raise KeyboardInterrupt
    return out

"""Stopping a long run on a signal as on Ctrl-C: SIGTERM (a batch scheduler's, or `kill`) raises KeyboardInterrupt,
so the optimiser saves its state and the run its session, as it does for SIGINT.

Python raises a signal handler's exception at the next bytecode of the main thread, which may be inside a finalizer
(a ``__del__`` or weakref callback: numba's cache writer has them). An exception there cannot propagate: Python
prints "Exception ignored in ..." with a traceback and goes on, so the interruption would be lost and a traceback
shown. :func:`interrupt_on_signals` also installs an unraisable hook that takes such a KeyboardInterrupt quietly and
delivers it again to the main thread shortly after (by SIGALRM), where it ends the run as intended.
"""

from __future__ import annotations

import signal
import sys
import threading

_previous_hook = None
REDELIVERY_DELAY = 0.01  # s, from a KeyboardInterrupt lost in a finalizer to its re-delivery


def raise_interrupt(signum, frame):
    """Signal handler: the signal is an interruption (KeyboardInterrupt), as Ctrl-C is."""
    raise KeyboardInterrupt


def _redeliver_interrupt(unraisable) -> None:
    """sys.unraisablehook: a KeyboardInterrupt that surfaced in a finalizer is raised again in the main thread, by
    a SIGALRM 10 ms later whose handler is :func:`raise_interrupt` (raised at once, it would land in this hook and
    be lost the same way; if it lands in another finalizer, this hook arms it again). Anything else goes to the
    hook that was there before."""
    if (unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt)
            and hasattr(signal, "setitimer") and signal.getsignal(signal.SIGALRM) is raise_interrupt):
        signal.setitimer(signal.ITIMER_REAL, REDELIVERY_DELAY)
        return
    (_previous_hook or sys.__unraisablehook__)(unraisable)


def drop_redelivery() -> None:
    """Between runs (a pool worker going idle): a re-delivery still pending from the run is cancelled, and a SIGALRM
    is ignored from now on. Only in the main thread, like the handlers."""
    if hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread():
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, signal.SIG_IGN)


def interrupt_on_signals(sigint: bool = True) -> bool:
    """SIGTERM (and, with ``sigint``, SIGINT, also where the shell started the process in the background and
    SIGINT is ignored) raise KeyboardInterrupt in the main thread; one raised inside a finalizer is re-delivered.
    Only in a process's main thread: elsewhere signals cannot be set, and the process's own handling stays.
    Returns whether the handlers were installed."""
    global _previous_hook
    if threading.current_thread() is not threading.main_thread():
        return False
    if sigint:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, raise_interrupt)
    if hasattr(signal, "setitimer"):  # not on Windows, where a lost interrupt is printed as before
        signal.signal(signal.SIGALRM, raise_interrupt)
    if sys.unraisablehook is not _redeliver_interrupt:
        _previous_hook = sys.unraisablehook
        sys.unraisablehook = _redeliver_interrupt
    return True

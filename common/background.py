"""One function call in a forked child process, overlapping the caller's work (physics-free).

`ForkedCall(fn, *args)` forks at once: the child inherits the caller's memory
as it is (large arrays, sparse factorizations held by C libraries: nothing is
pickled on the way in) and sends back only ``fn``'s return value, pickled
through a pipe. `result` waits for it, or re-raises the child's exception.
Where fork is unavailable (not POSIX, or a daemonic process such as a Dask
worker), or with the environment variable ``CMGPLATE_SERIAL=1``, the call
runs in the caller at construction, so results never depend on it.
`common.plotting.FigureWriter` is the pool for figure jobs whose arguments
are small enough to pickle.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable
from typing import Any

SERIAL_ENV = "CMGPLATE_SERIAL"


def fork_available() -> bool:
    """True when calls can run in forked children here.

    Needs POSIX fork, not switched off by ``CMGPLATE_SERIAL``, and a
    non-daemonic process: a daemonic one (a Dask worker, a multiprocessing
    pool worker) may not have children, so its calls run in the caller.
    """
    return (hasattr(os, "fork") and os.environ.get(SERIAL_ENV, "").strip() not in ("1", "true", "yes")
            and not mp.current_process().daemon)


def _die_with_parent() -> None:
    """Linux: this (child) process gets SIGKILL when its parent dies (a killed run leaves no writer behind)."""
    import signal

    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _child_signals() -> None:
    """The child leaves SIGINT to the parent (which cancels it), dies at once on SIGTERM (the parent's handler,
    inherited, would raise inside whatever runs), and dies with its parent."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()


def _child(conn, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
    _child_signals()
    t0 = time.perf_counter()
    try:
        out = (True, fn(*args, **kwargs), time.perf_counter() - t0)
    except BaseException as exc:  # sent to the parent, raised there
        exc.add_note("".join(traceback.format_exception(exc)).rstrip())
        out = (False, exc, time.perf_counter() - t0)
    try:
        conn.send(out)
    except Exception as exc:  # the value or the exception does not pickle
        conn.send((False, RuntimeError(f"background call: its result cannot be sent back ({exc})"), 0.0))
    conn.close()


class ForkedCall:
    """``fn(*args, **kwargs)`` in a forked child; ``result()`` returns its value. ``seconds``: its own run time."""

    def __init__(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        self.seconds = 0.0
        self._proc = None
        if not fork_available():
            t0 = time.perf_counter()
            try:
                self._out = (True, fn(*args, **kwargs))
            except Exception as exc:
                self._out = (False, exc)
            self.seconds = time.perf_counter() - t0
            return
        ctx = mp.get_context("fork")
        self._conn, child_end = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_child, args=(child_end, fn, args, kwargs), daemon=True)
        self._proc.start()
        child_end.close()

    @property
    def forked(self) -> bool:
        """True when the call runs in a child process."""
        return self._proc is not None

    def result(self) -> Any:
        """The call's return value (waits for the child); re-raises its exception."""
        if self._proc is not None:
            try:
                ok, value, self.seconds = self._conn.recv()
            except EOFError:
                self._proc.join()
                code = self._proc.exitcode
                self._out = (False, RuntimeError(f"background call: the child process died (exit code {code}; "
                                                 "out of memory?)"))
            else:
                self._out = (ok, value)
                self._proc.join()
            finally:
                self._conn.close()
                self._proc = None
        ok, value = self._out
        if not ok:
            raise value
        return value

    def cancel(self) -> None:
        """Stop the child (if still running) without waiting for its value."""
        if self._proc is not None:
            self._proc.terminate()
            self._proc.join()
            self._conn.close()
            self._proc = None
            self._out = (False, RuntimeError("background call cancelled"))

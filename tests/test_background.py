"""common.background.ForkedCall: the value or the exception of the call, forked or not."""

import os

import numpy as np
import pytest

from common.background import ForkedCall, fork_available


def _work(a, scale=1.0):
    return {"sum": float(a.sum() * scale), "pid": os.getpid()}


def _fail():
    raise ValueError("mounts.0.size: bad")


def _die():
    os._exit(3)


@pytest.mark.parametrize("serial", [False, True])
def test_value_and_exception(monkeypatch, serial):
    if serial:
        monkeypatch.setenv("CMGPLATE_SERIAL", "1")
    a = np.arange(10.0)
    job = ForkedCall(_work, a, scale=2.0)
    out = job.result()
    assert out["sum"] == 90.0
    assert job.forked is False
    assert (out["pid"] != os.getpid()) == (fork_available() and not serial)
    with pytest.raises(ValueError, match="mounts.0.size"):
        ForkedCall(_fail).result()


@pytest.mark.skipif(not fork_available(), reason="no fork here")
def test_dead_child_is_reported():
    with pytest.raises(RuntimeError, match="died"):
        ForkedCall(_die).result()


def _in_daemon(q):
    q.put(ForkedCall(os.getpid).result() == os.getpid())


@pytest.mark.skipif(not fork_available(), reason="no fork here")
def test_daemonic_process_runs_the_call_itself():
    """A daemonic process (e.g. a Dask worker) may not have children: the call runs inline there."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_in_daemon, args=(q,), daemon=True)
    p.start()
    assert q.get(timeout=60) is True
    p.join(timeout=60)

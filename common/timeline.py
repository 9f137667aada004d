"""An optional timeline of a run's events across its processes (diagnostics; physics-free).

With the environment variable ``CMGPLATE_TIMELINE=FILE`` set, `mark` appends
``<unix time> <pid> <event>`` to FILE, one ``write`` per line on a file opened
with ``O_APPEND``, so that a command and its forked workers can share the file
without interleaving. Unset (the normal case), `mark` does nothing.
``bench/couple.py --end-to-end`` reads the file (`read`) to show where the
wall time of ``python -m pipelines.couple`` goes, process by process.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

ENV = "CMGPLATE_TIMELINE"


def mark(event: str) -> None:
    """Record ``event`` (one line of text) with the time and this process's id, if a timeline is kept."""
    path = os.environ.get(ENV)
    if not path:
        return
    line = f"{time.time():.6f} {os.getpid()} {event}\n".encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
    finally:
        os.close(fd)


def read(path: str | Path) -> list[tuple[float, int, str]]:
    """The events of a timeline file: ``(unix time, pid, event)`` in time order."""
    rows = []
    for line in Path(path).read_text().splitlines():
        t, pid, event = line.split(" ", 2)
        rows.append((float(t), int(pid), event))
    return sorted(rows)

"""Bad input, kills, concurrency and a full disk against the real commands.

Every case starts from a folder holding a published plate set and couple set
(tiny plate, few frequencies) and asserts: the exit code, a message naming the
key or file, no traceback, no temporary or staging file left, and the previous
outputs byte-identical (or, after a kill during publication, the new set
complete once the next run has rolled it forward). Kills are placed with the
``CMGPLATE_FAULT_INJECT=<point>:<signal>`` hook of ``common.outputs``, so the
process dies exactly at the named step instead of after a guessed delay.
"""

import hashlib
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

from common.outputs import FAULT_ENV, LOCK_NAME, STAGING_PREFIX, OutputError, OutputSet, check_member
from fem.plate_file import PlateFileError, read_plate
from pipelines import build_plate, couple, validate
from pipelines.results_file import read_results

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--set", "mesh.element_size=0.1", "--set", "mesh.edge_size=0.025", "--set", "frequency.step_hz=10",
        "--set", "output.vtu=false", "--set", "output.png=false", "--quiet"]
COUPLE_FAST = ["--no-plots", "--sweep", "0:10000:500", "--quiet"]


def cli(module: str, args: list[str], fault: str | None = None, ulimit_kb: int | None = None, **popen):
    """Run ``python -m module args`` on this checkout (subprocess.Popen when ``popen`` is given)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    env.pop(FAULT_ENV, None)
    if fault:
        env[FAULT_ENV] = fault
    cmd = [sys.executable, "-m", module, *args]
    if ulimit_kb is not None:
        cmd = ["bash", "-c", f"ulimit -f {ulimit_kb}; exec {shlex.join(cmd)}"]
    if popen:
        return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


def snapshot(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (hidden ones included), by relative path."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def leftovers(folder: Path) -> list[str]:
    """Staging folders, temporary files and locks: nothing of the kind may stay after a run ends."""
    return sorted(p.name for p in folder.iterdir()
                  if p.name.startswith(STAGING_PREFIX) or ".tmp" in p.name or p.name == LOCK_NAME)


def manifest_consistent(folder: Path) -> None:
    """Every file a manifest lists is the one it lists (no file of another run under a final name)."""
    for m in folder.glob("*.manifest.json"):
        for name in json.loads(m.read_text())["files"]:
            check_member(folder / name)


@pytest.fixture(scope="module")
def published(tmp_path_factory):
    """A folder with a published plate set (plate.h5) and couple set (results.h5, CSVs)."""
    d = tmp_path_factory.mktemp("published")  # in-process: the tests below run the commands as processes
    assert build_plate.main([*TINY, "--out", str(d / "plate.h5")]) == 0
    assert couple.main(["--plate", str(d / "plate.h5"), "--out", str(d), *COUPLE_FAST]) == 0
    assert leftovers(d) == []
    return d


@pytest.fixture
def work(published, tmp_path):
    d = tmp_path / "out"
    shutil.copytree(published, d)
    return d


# ----------------------------------------------------------------------------
# bad input: exit 2, the key or file named, nothing changed (in-process: fast)
# ----------------------------------------------------------------------------
def _truncate(path: Path) -> Path:
    bad = path.with_name("damaged_" + path.name)
    bad.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return bad


# (command, args with {d} = the folder, words the message must contain); couple's figure workers start before
# its inputs are checked (~2 s of CPU a run), so only the first couple case runs with figures
BAD = [
    ("build_plate", ["--out", "{d}"], "is a folder"),
    ("build_plate", ["--out", "{d}/table5.csv/plate.h5"], "table5.csv' is a file"),
    ("build_plate", ["--set", "mesh.edge_size=1e-7", "--out", "{d}/plate.h5"], "mesh.edge_size"),
    ("build_plate", ["--max-memory", "50M", "--out", "{d}/plate.h5"], "--max-memory"),
    ("build_plate", ["--max-memory", "lots", "--out", "{d}/plate.h5"], "--max-memory 'lots'"),
    ("build_plate", ["--set", "mesh=5", "--out", "{d}/plate.h5"], "mesh"),
    ("couple", ["--cmg", ".", "--plate", "{d}/plate.h5", "--out", "{d}"], "--cmg '.'"),
    ("couple", ["--no-plots", "--plate", "{d}/plate.h5", "--out", "{d}/table5.csv"], "is a file"),
    ("couple", ["--no-plots", "--plate", "{truncated_plate}", "--out", "{d}"], "damaged_plate.h5"),
    ("couple", ["--no-plots", "--plate", "{d}/plate.h5", "--angles", "0:360:0.0001", "--out", "{d}"], "--angles"),
    ("couple", ["--no-plots", "--plate", "{d}/plate.h5", "--set", "speed_rpm=1e9", "--out", "{d}"], "speed_rpm"),
    ("couple", ["--no-plots", "--plate", "{d}/plate.h5", "--set", "servo.stiffness=0", "--out", "{d}"], "servo.stiffness"),
    ("couple", ["--no-plots", "--plate", "{d}/plate.h5", "--max-memory", "1k", "--out", "{d}"], "--max-memory"),
    ("validate", ["--plate", "{d}/plate.h5", "--results", "{truncated_results}", "--out", "{d}"], "damaged_results.h5"),
    ("validate", ["--plate", "{d}/plate.h5", "--results", "{d}/results.h5", "--duration", "1e6", "--out", "{d}"],
     "--duration"),
]


@pytest.mark.parametrize("command, args, words", BAD, ids=[f"{c}:{w}" for c, _, w in BAD])
def test_bad_input_refused_and_nothing_changed(work, capsys, command, args, words):
    subs = {"d": str(work), "truncated_plate": str(_truncate(work / "plate.h5")),
            "truncated_results": str(_truncate(work / "results.h5"))}
    before = snapshot(work)
    main = {"build_plate": build_plate.main, "couple": couple.main, "validate": validate.main}[command]
    args = [a.format(**subs) for a in args]
    rc = main(TINY + args if command == "build_plate" else args + ["--quiet"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert words in err, err
    assert "Traceback" not in err
    assert snapshot(work) == before
    assert leftovers(work) == []


def test_read_only_folder(work, capsys):
    if os.geteuid() == 0:
        pytest.skip("root ignores folder permissions")
    before = snapshot(work)
    work.chmod(0o555)
    try:
        rc = couple.main(["--plate", str(work / "plate.h5"), "--out", str(work), *COUPLE_FAST])
    finally:
        work.chmod(0o755)
    assert rc == 2 and "not writable" in capsys.readouterr().err
    assert snapshot(work) == before


# ----------------------------------------------------------------------------
# kills at chosen steps
# ----------------------------------------------------------------------------
def _final_files(before: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in before.items() if not k.startswith(".")}


@pytest.mark.parametrize("command, point, sig", [
    ("build_plate", "computed", "SIGKILL"),
    ("build_plate", "written", "SIGINT"),
    ("couple", "prepared", "SIGTERM"),
    ("couple", "computed", "SIGINT"),
])
def test_killed_run_keeps_previous_outputs(work, command, point, sig):
    before = snapshot(work)
    args = ([*TINY, "--out", str(work / "plate.h5")] if command == "build_plate"
            else ["--plate", str(work / "plate.h5"), "--out", str(work), *COUPLE_FAST])
    r = cli(f"pipelines.{command}", args, fault=f"{point}:{sig}")
    signum = getattr(signal, sig)
    if sig == "SIGKILL":
        assert r.returncode == -signum
    else:  # honoured: one line, 128 + signal, cleaned up
        assert r.returncode == 128 + signum, r.stderr
        assert f"interrupted by {sig}" in r.stderr and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    after = snapshot(work)
    assert _final_files(after) == _final_files(before)  # previous outputs byte-identical
    manifest_consistent(work)
    if sig != "SIGKILL":
        assert leftovers(work) == []
    else:  # a dead run's staging folder: the next run removes it
        assert leftovers(work)
        with OutputSet(work, "next") as oset:
            oset.prepare()
        assert leftovers(work) == [] and snapshot(work) == before


def test_killed_while_publishing_is_detected_then_completed(work):
    """SIGKILL after the first file was moved: readers refuse the half-published set; the next run finishes it."""
    old = read_plate(work / "plate.h5").content_sha256
    r = cli("pipelines.build_plate", [*TINY, "--set", "damping.ratio=0.02", "--out", str(work / "plate.h5")],
            fault="published-1:SIGKILL")
    assert r.returncode == -signal.SIGKILL
    with pytest.raises(PlateFileError, match="plate.h5"):
        read_plate(work / "plate.h5")
    r = cli("pipelines.couple", ["--plate", str(work / "plate.h5"), "--out", str(work), *COUPLE_FAST])
    assert r.returncode == 2 and "plate.h5" in r.stderr and "Traceback" not in r.stderr
    with OutputSet(work, "plate") as oset:  # the next run into the folder rolls the publication forward
        oset.prepare()
    new = read_plate(work / "plate.h5")
    assert new.content_sha256 != old and new.damping.value == pytest.approx(0.02)
    manifest_consistent(work)
    assert leftovers(work) == []


def test_killed_after_commit_rolls_forward(work):
    """SIGKILL after the manifest was written into the staging folder (before any move): old set still in place,
    readers refuse it as unfinished, and the next run publishes the new set whole."""
    before = snapshot(work)
    r = cli("pipelines.couple", ["--plate", str(work / "plate.h5"), "--out", str(work), "--angles", "0,90",
                                 *COUPLE_FAST], fault="committed:SIGKILL")
    assert r.returncode == -signal.SIGKILL
    assert _final_files(snapshot(work)) == _final_files(before)
    with pytest.raises(ValueError, match="killed while publishing"):
        read_results(work / "results.h5")
    with OutputSet(work, "next") as oset:
        oset.prepare()
    assert list(read_results(work / "results.h5").gimbal_angle_deg) == [0.0, 90.0]
    manifest_consistent(work)
    assert leftovers(work) == []


# ----------------------------------------------------------------------------
# two runs into one folder; a file-size limit
# ----------------------------------------------------------------------------
def test_second_run_into_a_locked_folder_fails_at_once(work):
    before = snapshot(work)
    first = cli("pipelines.couple", ["--plate", str(work / "plate.h5"), "--out", str(work), *COUPLE_FAST],
                fault="prepared:SIGSTOP", popen=True)
    try:
        for _ in range(600):  # wait until the first run holds the lock and stopped itself
            if (work / LOCK_NAME).exists() and any(p.name.startswith(STAGING_PREFIX) for p in work.iterdir()):
                break
            time.sleep(0.1)
        t0 = time.perf_counter()
        second = cli("pipelines.couple", ["--plate", str(work / "plate.h5"), "--out", str(work), *COUPLE_FAST])
        assert second.returncode == 2 and "in use by another run" in second.stderr, second.stderr
        assert "Traceback" not in second.stderr
        assert time.perf_counter() - t0 < 60  # did not wait for the first run
    finally:
        first.send_signal(signal.SIGCONT)
        out, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    manifest_consistent(work)
    assert leftovers(work) == []
    assert snapshot(work).keys() == before.keys()


def test_file_size_limit_keeps_previous_outputs(work):
    before = snapshot(work)
    r = cli("pipelines.couple", ["--plate", str(work / "plate.h5"), "--out", str(work), *COUPLE_FAST], ulimit_kb=64)
    assert r.returncode == 2, r.stderr
    assert "no space left on device" in r.stderr and "bytes" in r.stderr and "Traceback" not in r.stderr
    assert snapshot(work) == before
    assert leftovers(work) == []
    with h5py.File(work / "results.h5") as f:  # still the previous, complete file
        assert f.attrs["schema"] == "cmgplate.results"


def test_output_set_manifest_and_check_member(tmp_path):
    """Unit level: publish writes the manifest last; a changed file is refused by readers; stale files of the
    previous run of the set that this run did not write are removed."""
    with OutputSet(tmp_path, "s") as o:
        o.prepare()
        (o / "a.txt").write_text("1")
        (o / "b.txt").write_text("2")
        o.publish()
    doc = json.loads((tmp_path / "s.manifest.json").read_text())
    assert sorted(doc["files"]) == ["a.txt", "b.txt"]
    with OutputSet(tmp_path, "s") as o:
        o.prepare()
        (o / "a.txt").write_text("3")
        o.publish()
    assert not (tmp_path / "b.txt").exists() and (tmp_path / "a.txt").read_text() == "3"
    (tmp_path / "a.txt").write_text("edited")
    with pytest.raises(OutputError, match="a.txt"):
        check_member(tmp_path / "a.txt")
    assert leftovers(tmp_path) == []

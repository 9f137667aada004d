"""Design studies on Dask: spec errors, sampling, bit-for-bit equality with couple,
local vs a real distributed cluster, kill + resume, plate cache reuse."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

pytest.importorskip("distributed")

from fem.plate_file import read_plate  # noqa: E402
from pipelines.study.__main__ import main as study_main  # noqa: E402
from pipelines.study.report import load_study, write_report  # noqa: E402
from pipelines.study.runner import run_study  # noqa: E402
from pipelines.study.sampling import make_cases  # noqa: E402
from pipelines.study.spec import StudyError, load_spec, parse_spec  # noqa: E402

from conftest import COARSE_PLATE  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ANGLES = [0.0, 90.0, 210.0]


def plate_table() -> str:
    """The coarse test plate as the study's fixed [plate] table."""
    lines = []
    for item in COARSE_PLATE:
        k, v = item.split("=", 1)
        lines.append(f'"{k}" = {v}')
    return "\n".join(lines)


def write_study(folder: Path, name: str, body: str, method: str = "grid", extra: str = "") -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f"""[study]
name = "{name}"
method = "{method}"
outputs = ["table5", "fundamental_loads", "mount_accel", "natural_frequencies"]
angles_deg = {ANGLES}
{extra}
[plate]
{plate_table()}
{body}
""")
    return path


@pytest.fixture(scope="module")
def cache(coarse_plate_file, tmp_path_factory) -> Path:
    """A plate cache holding the session's coarse plate under its configuration digest."""
    d = tmp_path_factory.mktemp("plate_cache")
    plate = read_plate(coarse_plate_file)
    shutil.copy(coarse_plate_file, d / f"{plate.config_sha256}.h5")
    return d



def test_plate_cache_does_not_serve_an_older_plate_schema(coarse_plate_file, tmp_path):
    """A v2 plate file (mode-first shapes) under the right digest is not reused: the case rebuilds it."""
    from pipelines.study.plate_cache import cached_path, is_cached

    digest = read_plate(coarse_plate_file).config_sha256
    path = cached_path(tmp_path, digest)
    shutil.copy(coarse_plate_file, path)
    assert is_cached(tmp_path, digest)
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = 2
    assert not is_cached(tmp_path, digest)

CMG_GRID = """
[[vary]]
key = "cmg.gimbal_bearings.radial_stiffness"
values = [5.0e7, 1.0e8]
[[vary]]
key = "analysis.plate_compliance_scale"
values = [1.0, 4.0]
"""


@pytest.fixture(scope="module")
def local_run(tmp_path_factory, cache):
    """A 4-case CMG-only grid study on a local Dask cluster (2 workers)."""
    d = tmp_path_factory.mktemp("study_local")
    spec = load_spec(write_study(d, "cmg_grid", CMG_GRID))
    run = run_study(spec, d / "out", cache=cache, workers=2, progress=False)
    return spec, run


# ------------------------------------------------------------------ spec and sampling
@pytest.mark.parametrize("body, method, message", [
    ('[[vary]]\nkey = "cmg.no_such_key"\nvalues = [1.0]', "grid", "unknown CMG parameter"),
    ('[[vary]]\nkey = "plate.mesh.no_such_key"\nvalues = [1.0]', "grid", "plate.mesh.no_such_key"),
    ('[[vary]]\nkey = "speed_rpm"\nvalues = [1.0]', "grid", "expected 'plate.<key>'"),
    ('[[vary]]\nkey = "cmg.speed_rpm"\nvalues = []', "grid", "non-empty list"),
    ('[[vary]]\nkey = "cmg.speed_rpm"\ndistribution = "normal"\nmean = 6000.0\nstd = -1.0', "random", "std > 0"),
    ('[[vary]]\nkey = "cmg.speed_rpm"\ndistribution = "weibull"\nk = 1.0', "random", "expected one of"),
    ('[[vary]]\nkey = "cmg.speed_rpm"\ndistribution = "uniform"\nlow = 2.0\nhigh = 1.0', "lhs", "high > low"),
    ("", "grid", "at least one [[vary]]"),
])
def test_bad_study_files_give_clear_errors_and_write_nothing(tmp_path, cache, capsys, body, method, message):
    path = write_study(tmp_path, "bad", body, method=method, extra="samples = 3" if method != "grid" else "")
    out = tmp_path / "out"
    assert study_main([str(path), "--out", str(out), "--cache", str(cache), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_too_large_study_needs_yes_and_unreachable_scheduler_is_an_error(tmp_path, cache, capsys):
    body = '[[vary]]\nkey = "cmg.speed_rpm"\nvalues = [5000.0, 6000.0, 7000.0]'
    path = write_study(tmp_path, "big", body, extra="max_cases = 2")
    assert study_main([str(path), "--out", str(tmp_path / "o1"), "--cache", str(cache), "--quiet"]) == 2
    assert "pass --yes" in capsys.readouterr().err
    spec = load_spec(write_study(tmp_path, "remote", body))
    with pytest.raises(StudyError, match="cannot connect"):
        run_study(spec, tmp_path / "o2", cache=cache, scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0)
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()


def test_random_and_lhs_samples_are_reproducible_and_lhs_is_stratified():
    text = """[study]
method = "{m}"
samples = 40
seed = 7
[[vary]]
key = "cmg.speed_rpm"
distribution = "uniform"
low = 5000.0
high = 7000.0
[[vary]]
key = "cmg.imbalance.static"
distribution = "lognormal"
median = 1.0e-5
sigma = 0.3
[[vary]]
key = "cmg.servo.stiffness"
distribution = "normal"
mean = 5.0e3
std = 500.0
"""
    import tomllib

    for m in ("random", "lhs"):
        spec = parse_spec(tomllib.loads(text.format(m=m)), text)
        a, b = make_cases(spec), make_cases(spec)
        assert a == b
        other = parse_spec(tomllib.loads(text.format(m=m).replace("seed = 7", "seed = 8")), text)
        assert make_cases(other) != a
    # LHS: every variable has exactly one sample in each of the 40 equal-probability strata
    from scipy import stats

    cases = make_cases(parse_spec(tomllib.loads(text.format(m="lhs")), text))
    speed = np.array([c["cmg.speed_rpm"] for c in cases])
    u = (speed - 5000.0) / 2000.0
    assert sorted(np.floor(u * 40).astype(int)) == list(range(40))
    imb = np.array([c["cmg.imbalance.static"] for c in cases])
    u = stats.norm.cdf(np.log(imb / 1e-5) / 0.3)
    assert sorted(np.floor(u * 40).astype(int)) == list(range(40))


# ------------------------------------------------------------------ physics and equality
def test_case_equals_couple_bit_for_bit(local_run, cache, tmp_path):
    """Case (k = 1e8, scale 1) equals python -m pipelines.couple on the same plate file."""
    from pipelines import couple

    spec, run = local_run
    assert run.n_done == 4 and run.n_failed == 0 and run.n_plates_built == 0
    s = load_study(run.store_path)["data"]
    i = int(np.flatnonzero((s["value_cmg__gimbal_bearings__radial_stiffness"] == 1e8)
                           & (s["value_analysis__plate_compliance_scale"] == 1.0))[0])
    plate_file = cache / f"{s['plate_digest'][i]}.h5"
    args = couple.parse_args(["--plate", str(plate_file), "--angles", ",".join(str(a) for a in ANGLES),
                              "--set", "gimbal_bearings.radial_stiffness=1e8", "--allow-stale", "--quiet"])
    res, _, tables = couple.run(args)
    d = res.datasets
    assert np.array_equal(s["load_flexible"][i], res.one("flexible/reaction_load_fundamental"))
    assert np.array_equal(s["load_rigid"][i], res.one("rigid/reaction_load_fundamental"))
    assert np.array_equal(s["accel_flexible"][i], res.one("flexible/mount_accel_fundamental"))
    fn = d["flexible/natural_frequency_hz"]
    assert np.array_equal(s["natural_frequency_hz"][i][:, : fn.shape[1]], fn)


def test_compliance_scale_equals_a_softer_plate(local_run):
    """Scaling the plate receptance by s is the same as dividing its stiffness and mass by s:
    the coupled natural frequencies from the scaled Craig-Bampton model are the peaks of the scaled FBS,
    and a much softer mount isolates (flexible Fz below rigid, the paper's finding)."""
    _, run = local_run
    s = load_study(run.store_path)["data"]
    scale = s["value_analysis__plate_compliance_scale"]
    soft, stiff = scale == 4.0, scale == 1.0
    assert np.all(s["table5_ratio"][stiff, 2] > 1.0)  # bounce above 100 Hz: Fz amplified
    assert np.all(s["table5_ratio"][soft, 2] < 1.0)  # bounce well below: Fz isolated
    np.testing.assert_allclose(s["table5_rigid"][soft], s["table5_rigid"][stiff], rtol=0, atol=0)
    # softer mount: every coupled frequency at theta = 0 lower
    assert np.all(np.nanmax(s["natural_frequency_hz"][soft][:, 0, :4], axis=-1)
                  < np.nanmax(s["natural_frequency_hz"][stiff][:, 0, :4], axis=-1))


def test_plate_variations_build_each_plate_once_and_reuse_the_cache(tmp_path, cache):
    body = """
[[vary]]
key = "plate.damping.ratio"
values = [0.01, 0.02]
[[vary]]
key = "cmg.speed_rpm"
values = [5000.0, 6000.0]
"""
    own_cache = tmp_path / "cache"
    shutil.copytree(cache, own_cache)
    spec = load_spec(write_study(tmp_path, "plates", body))
    # worker processes (daemonic: the plate build inside them cannot fork its Craig-Bampton child)
    run = run_study(spec, tmp_path / "o1", cache=own_cache, workers=2, progress=False, processes=True)
    assert (run.n_done, run.n_failed, run.n_plates_built) == (4, 0, 1)  # damping 0.01 is the cached plate
    run2 = run_study(spec, tmp_path / "o2", cache=own_cache, workers=1, progress=False, processes=False)
    assert (run2.n_done, run2.n_plates_built) == (4, 0)
    a, b = load_study(run.store_path)["data"], load_study(run2.store_path)["data"]
    assert np.array_equal(a["load_flexible"], b["load_flexible"])
    # --workers 0: no Dask, the plate built and the cases run in this process (a fresh copy of the cache: the
    # damping 0.02 plate is built again here), the same study file contents
    fresh = tmp_path / "cache0"
    shutil.copytree(cache, fresh)
    run0 = run_study(spec, tmp_path / "o0", cache=fresh, workers=0, progress=False)
    assert (run0.n_done, run0.n_failed, run0.n_plates_built) == (4, 0, 1)
    c = load_study(run0.store_path)["data"]
    for k in ("load_flexible", "load_rigid", "accel_flexible", "status"):
        assert np.array_equal(a[k], c[k]), k
    with pytest.raises(StudyError, match="takes no --scheduler"):
        run_study(spec, tmp_path / "o3", cache=fresh, workers=0, scheduler="tcp://127.0.0.1:9", progress=False)
    # the study's cached plate equals what python -m pipelines.build_plate writes for the same keys
    from fem.plate_file import read_plate
    from pipelines import build_plate

    built = tmp_path / "own" / "plate.h5"
    assert build_plate.main([*sum((["--set", s] for s in COARSE_PLATE), []), "--set", "damping.ratio=0.02",
                             "--out", str(built), "--quiet"]) == 0
    own = read_plate(built)
    j = int(np.flatnonzero(a["value_plate__damping__ratio"] == 0.02)[0])
    cached = read_plate(own_cache / f"{a['plate_digest'][j]}.h5")
    for field in ("H", "modal_frequency_hz", "mount_shapes", "residual_flexibility", "cb_K_bb"):
        assert np.array_equal(getattr(own, field), getattr(cached, field)), field
    # more damping, lower coupled resonance amplification: the 2 % plate's loads differ
    dr = a["value_plate__damping__ratio"]
    assert not np.allclose(a["load_flexible"][dr == 0.01], a["load_flexible"][dr == 0.02])


def test_failed_case_is_recorded_and_the_study_goes_on(tmp_path, cache):
    body = """
[[cases]]
"cmg.speed_rpm" = 6000.0
[[cases]]
"cmg.flywheel.mass" = -1.0
[[cases]]
"plate.mounts.0.size" = -0.1
"""
    spec = load_spec(write_study(tmp_path, "failing", body, method="cases"))
    run = run_study(spec, tmp_path / "o", cache=cache, workers=1, progress=False, processes=False)
    s = load_study(run.store_path)["data"]
    assert list(s["status"]) == ["done", "failed", "failed"]
    assert "flywheel.mass" in s["error"][1] and "mounts" in s["error"][2]
    assert np.all(np.isnan(s["table5_ratio"][1:]))
    written = write_report(run.store_path)
    assert (tmp_path / "o" / "statistics.csv") in written


# ------------------------------------------------------------------ distributed, kill, resume
def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["MPLBACKEND"] = "Agg"
    return env


def test_real_cluster_gives_identical_results_and_survives_a_worker_kill(local_run, tmp_path, cache):
    """dask scheduler + two dask worker processes on localhost, started and stopped here."""
    spec, run = local_run
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
                              env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(200):
            if sched_file.is_file() and sched_file.stat().st_size > 0:
                break
            time.sleep(0.1)
        import json

        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                                           "--nthreads", "1", "--nworkers", "1", "--no-dashboard", "--no-nanny"],
                                          env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        killed = []

        def kill_one_worker(_result):
            if not killed:
                procs[1].kill()
                killed.append(True)

        remote = run_study(spec, tmp_path / "remote", cache=cache, scheduler=address, progress=False,
                           on_result=kill_one_worker)
        assert killed and remote.n_done == 4 and remote.n_failed == 0
        a, b = load_study(run.store_path)["data"], load_study(remote.store_path)["data"]
        for k in ("load_flexible", "load_rigid", "accel_flexible", "table5_ratio", "natural_frequency_hz"):
            assert np.array_equal(a[k], b[k], equal_nan=True), k
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_killed_study_resumes_without_loss_or_duplicates(tmp_path, cache, local_run):
    phases = [0.0, np.pi, 0.5, 1.0, 1.5, 2.0, 2.5, 4.0]
    body = f'[[vary]]\nkey = "cmg.imbalance.static_phase_rad"\nvalues = {[float(p) for p in phases]}'
    path = write_study(tmp_path, "resume", body)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pipelines.study", str(path), "--out", str(out), "--cache", str(cache),
           "--workers", "1", "--quiet", "--no-report"]
    p = subprocess.Popen(cmd, env=_env(), cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         start_new_session=True)
    journal = out / "journal"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(journal.glob("part_*.npz"))) < 2 and p.poll() is None:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    from pipelines.study.store import StudyStore

    done_before = StudyStore(out).finished_ids()
    before = {f.name: f.read_bytes() for f in journal.glob("part_*.npz")}
    assert 2 <= len(done_before) < 8
    r = subprocess.run(cmd + ["--resume"], env=_env(), cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{len(done_before)} finished earlier" in r.stdout
    entries = StudyStore(out).journal_entries()
    assert sorted(entries) == list(range(8))  # every case once (a case id is a key: no duplicates)
    n_held = 0
    for part in set(entries.values()):
        with np.load(part) as z:
            n_held += len(z["case_ids"])
    assert n_held == 8
    assert all((journal / n).read_bytes() == b for n, b in before.items())  # nothing recomputed
    s = load_study(out / "study.h5")["data"]
    assert list(s["status"]) == ["done"] * 8
    # linear in the forcing: L(phi) = S e^{i phi} + D (static and dynamic parts), S and D from phi = 0, pi
    for key in ("load_flexible", "load_rigid"):
        L = s[key]
        S, D = (L[0] - L[1]) / 2, (L[0] + L[1]) / 2
        pred = S[None] * np.exp(1j * np.array(phases))[:, None, None] + D[None]
        np.testing.assert_allclose(L, pred, rtol=0, atol=1e-9 * np.abs(L).max())


def test_study_file_opens_with_xarray(local_run):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    _, run = local_run
    with xr.open_dataset(run.store_path, engine="h5netcdf") as ds:
        fz = ds["table5_ratio"].sel(load="Fz")
        assert fz.dims == ("case",) and fz.size == 4
        assert ds["load_flexible"].dims == ("case", "gimbal_angle", "load")
        assert ds["gimbal_angle"].attrs["units"] == "deg"
        assert all("units" in ds[v].attrs for v in ds.data_vars)


def test_paper_findings_are_measured_as_stated():
    """The checker on synthetic loads built to satisfy (or violate) each statement."""
    from pipelines.study import paper

    th = np.arange(0.0, 360.0, 30.0)
    c, s = np.abs(np.cos(np.deg2rad(th))), np.abs(np.sin(np.deg2rad(th)))
    rigid = np.stack([2 * c + 0.1, 1.4 + 0 * th, 2 * s + 0.1, 0.5 + 0.02 * c, 0.4 * c + 0.01, 0.04 * s + 0.001], -1)
    shifted = np.abs(np.cos(np.deg2rad(th - 120.0)))  # Fz extremes 30 deg to the right of the rigid ones
    flex = np.stack([3 * c + 0.3, 3.0 + c, 1.0 * shifted + 0.1, 0.9 + 0.3 * s, 0.8 * c + 0.1, 0.06 * c + 0.002], -1)
    assert paper.rigid_fy_mx_invariant(flex, rigid, th)[1]
    assert paper.rigid_extremes_at_90(flex, rigid, th)[1]
    assert paper.flexible_all_vary(flex, rigid, th)[1]
    assert paper.flexible_fz_shift_30(flex, rigid, th)[1]
    assert paper.flexible_mz_reversed(flex, rigid, th)[1]
    assert paper.rigid_force_means_close(flex, rigid, th)[1]
    assert paper.flexible_higher_except_fz(flex, rigid, th)[1]
    assert paper.flexible_fz_lowest_force(flex, rigid, th)[1]
    # and the opposite cases are reported as not holding
    assert not paper.rigid_fy_mx_invariant(rigid[:, [2, 0, 1, 4, 3, 5]], rigid[:, [2, 0, 1, 4, 3, 5]], th)[1]
    assert not paper.flexible_fz_shift_30(rigid, rigid, th)[1]
    assert not paper.flexible_mz_reversed(rigid, rigid, th)[1]
    assert not paper.flexible_higher_except_fz(rigid * 1.1, rigid, th)[1]
    assert not paper.rigid_force_means_close(flex, flex * [1, 3, 1, 1, 1, 1], th)[1]


def test_sensitivity_recovers_known_standardized_coefficients():
    """y = 3 a - b + 0 c + noise: SRC = slope * std(x) / std(y), R^2 of the linear fit near 1."""
    from pipelines.study.report import sensitivity

    rng = np.random.default_rng(3)
    a, b, c = rng.normal(size=(3, 400))
    y = 3 * a - b + 0.01 * rng.normal(size=400)
    rows = sensitivity({"a": a, "b": b, "c": c}, {"y": y}, np.ones(400, bool))
    src = {r["input"]: r["src"] for r in rows}
    sy = y.std()
    np.testing.assert_allclose(src["a"], 3 * a.std() / sy, rtol=2e-3)
    np.testing.assert_allclose(src["b"], -b.std() / sy, rtol=2e-3)
    assert abs(src["c"]) < 5e-3 and rows[0]["r2_linear"] > 0.9999


def test_cluster_study_jitter_follows_superposition_over_a_cmg_phase(tmp_path):
    """Vary one CMG's imbalance phase in the 4-CMG pyramid (one speed line): with a, b the
    other CMGs' and this CMG's complex contributions, |a+b|^2 + |a-b|^2 = |a+ib|^2 + |a-ib|^2
    per point and component, and the worst case over the relative phases does not change."""
    from _cluster_plate import COARSE, PLATE_TOML, cluster_plate

    from fem.config import PlateConfig

    cache = tmp_path / "cache"
    cache.mkdir()
    shutil.copy(cluster_plate()[1], cache / f"{PlateConfig.load(PLATE_TOML, COARSE).digest()}.h5")
    plate = "\n".join(f'"{k}" = {v}' for k, v in (item.split("=", 1) for item in COARSE))
    path = tmp_path / "cluster_study.toml"
    path.write_text(f"""[study]
name = "phase"
method = "grid"
outputs = ["jitter"]
plate_config = "{PLATE_TOML}"
cluster_file = "{ROOT / 'pipelines' / 'clusters' / 'pyramid4.toml'}"
[plate]
{plate}
[cluster]
envelope_angles = 2
[[vary]]
key = "cluster.cmg.1.phase_deg"
values = [0.0, 90.0, 180.0, 270.0]
""")
    run = run_study(load_spec(path), tmp_path / "out", cache=cache, workers=1, progress=False, processes=False)
    assert (run.n_done, run.n_plates_built) == (4, 0)
    s = load_study(run.store_path)["data"]
    g = s["jitter_given"][:, 0] ** 2  # [phase, point, quantity], one speed line
    np.testing.assert_allclose(g[0] + g[2], g[1] + g[3], rtol=1e-9)
    w = s["jitter_worst_phase"][:, 0]
    np.testing.assert_allclose(w, w[:1].repeat(4, 0), rtol=1e-12)
    assert np.all(s["jitter_given"] <= s["jitter_worst_phase"] * (1 + 1e-12))
    assert np.all(s["jitter_envelope_max"] > 0)
    with pytest.raises(StudyError, match="cluster"):
        bad = path.read_text().replace("cluster.cmg.1.phase_deg", "cluster.cmg.9.phase_deg")
        path.write_text(bad)
        run_study(load_spec(path), tmp_path / "out2", cache=cache, workers=1, progress=False, processes=False)
    assert not (tmp_path / "out2").exists()


# ------------------------------------------------------------------ bad study-level input (issue 21, items 12 and 14)
def _study_cmd(path: Path, out: Path, cache: Path, *extra: str) -> list[str]:
    return [str(path), "--out", str(out), "--cache", str(cache), "--quiet", *extra]


@pytest.mark.parametrize("what", ["plate_config", "cmg_file", "plate_config_key", "memory_limit", "out_under_file",
                                  "out_not_writable", "cache_under_file"])
def test_study_level_input_errors_stop_before_any_case(tmp_path, cache, capsys, monkeypatch, what):
    """Exit 2 with one line naming the option or file, before a cluster starts or the folder is made (these were
    exit 0 with every case 'failed', or a ValueError / PermissionError traceback)."""
    body = '[[vary]]\nkey = "cmg.speed_rpm"\nvalues = [6000.0]'
    (tmp_path / "notes.txt").write_text("speed = fast\n[[[")
    (tmp_path / "bad_key.toml").write_text("[mesh]\nno_such_key = 1\n")
    extra, args, out = "", [], tmp_path / "out"
    if what == "plate_config":
        extra, words = 'plate_config = "notes.txt"', "study.plate_config"
    elif what == "cmg_file":
        extra, words = 'cmg_file = "notes.txt"', "study.cmg_file"
    elif what == "plate_config_key":
        extra, words = 'plate_config = "bad_key.toml"', "no_such_key"
    elif what == "memory_limit":
        args, words = ["--memory-limit", "lots"], "--memory-limit 'lots'"
    elif what == "out_under_file":
        out, words = tmp_path / "notes.txt" / "study", "is a file, not a folder"
    elif what == "cache_under_file":
        cache, words = tmp_path / "notes.txt" / "cache", "--cache"
    else:  # root ignores permissions: the check is os.access, mocked to say what a read-only folder says
        monkeypatch.setattr(os, "access", lambda p, m: False)
        words = "is not writable"
    path = write_study(tmp_path, "bad_input", body, extra=extra)
    rc = study_main(_study_cmd(path, out, cache, *args))
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def _rewrite_part(part: Path, change, rehash: bool) -> None:
    """Load a journal part, ``change(arrays)``, save it again (with a recomputed hash if ``rehash``)."""
    from pipelines.study.store import DIGEST_KEY, part_digest

    with np.load(part) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    if rehash:
        arrays[DIGEST_KEY] = np.array(part_digest({k: v for k, v in arrays.items() if k != DIGEST_KEY}))
    with open(part, "wb") as f:
        np.savez(f, **arrays)


def _times_ten(a: dict) -> None:
    for k in a:
        if "_out_table5" in k:
            a[k] = a[k] * 10


@pytest.mark.parametrize("damage, words", [
    ("flipped_byte", "is damaged"),
    ("object_array", "holds Python objects"),
    ("wrong_shape", "with shape (3,)"),
    ("table5_times_ten", "does not match its content hash"),
    ("no_hash", "has no content hash"),
    ("bad_meta", "no valid metadata for case"),
])
def test_resume_refuses_a_damaged_or_changed_journal_part(local_run, tmp_path, cache, capsys, damage, words):
    """--resume checks every journal part before anything runs; a valid part whose Table 5 numbers were multiplied
    by 10 (it went into study.h5: Fz 10x) is refused like a damaged one, exit 2, study.h5 untouched."""
    spec, run = local_run
    out = tmp_path / "out"
    shutil.copytree(run.store_path.parent, out)
    part = sorted((out / "journal").glob("part_*.npz"))[0]
    if damage == "flipped_byte":
        raw = bytearray(part.read_bytes())
        raw[len(raw) // 2] ^= 0xFF
        part.write_bytes(bytes(raw))
    elif damage == "object_array":
        _rewrite_part(part, lambda a: a.update(case_ids=np.array([0, "x"], dtype=object)), rehash=False)
    elif damage == "wrong_shape":
        def shrink(a):
            k = next(k for k in a if k.endswith("_out_table5_flexible"))
            a[k] = a[k][:3]
        _rewrite_part(part, shrink, rehash=True)
    elif damage == "table5_times_ten":
        _rewrite_part(part, _times_ten, rehash=False)
    elif damage == "no_hash":
        _rewrite_part(part, lambda a: a.pop("content_sha256"), rehash=False)
    else:
        _rewrite_part(part, lambda a: a.update({k: np.array("{}") for k in a if k.endswith("_meta")}), rehash=True)
    before = (out / "study.h5").read_bytes()
    rc = study_main(_study_cmd(run.store_path.parent.parent / "cmg_grid.toml", out, cache, "--resume"))
    err = capsys.readouterr().err
    assert rc == 2 and part.name in err and words in err and "--resume" in err and "Traceback" not in err, err
    assert (out / "study.h5").read_bytes() == before


def test_journal_parts_carry_their_content_hash(local_run):
    """Every part the study wrote passes the check; the hash covers the numbers (x10 changes it)."""
    from pipelines.study.store import DIGEST_KEY, part_digest, read_part

    _, run = local_run
    parts = sorted((run.store_path.parent / "journal").glob("part_*.npz"))
    assert parts
    for p in parts:
        arrays = read_part(p, len(ANGLES))
        with np.load(p) as z:
            assert str(z[DIGEST_KEY]) == part_digest(arrays)
        changed = dict(arrays)
        _times_ten(changed)
        assert part_digest(changed) != part_digest(arrays)

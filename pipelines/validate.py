"""Validate the DSM with an independent multibody simulation: ``python -m pipelines.validate``.

For every gimbal angle of the couple run (or ``--angles``), builds a nonlinear
Exudyn model of the CMG (rigid flywheel with its imbalance as geometry, free
spin at the operating speed; gimbal; bracket; bearing and servo
spring-dampers) on the plate (Craig-Bampton superelement from the plate file)
and on a rigid base, integrates it with a fixed step from rest, samples at
2048 Hz, and takes the windowed (Hann squared) DFT at the spin frequency after the
settling time. Compares the mount accelerations and reaction loads with the
DSM results in ``results.h5`` (``python -m pipelines.couple``) and writes
``validation.h5``, ``validation.csv``, ``fig16_mount_accel_validation.png``
and ``validation_loads.png`` to ``--out``. Needs ``pip install -e .[validate]``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

import cmg
from cmg.mounted import frequency_domain_reference
from common import resources
from common.cli import exit_bad_input, parse_angles, parse_overrides
from common.files import file_sha256
from common.outputs import OutputSet, guarded_main
from fem.plate_file import PlateFileError, read_plate

from . import estimate
from .multibody.compare import compare
from .multibody.fft import WINDOWS, select_record
from .multibody.model import IntegrationSettings, TimeHistory, exudyn_version, simulate
from .multibody.output import ValidationResults, summary_text, write_csv, write_validation_h5
from .multibody.plate_body import PlateSuperelement, plate_superelement
from .multibody.plots import plot_versus_angle
from .multibody.runner import AngleResult, angle_result
from .results_file import CoupleResults, read_results

DEFAULT_PLATE = Path("out/plate.h5")
DEFAULT_RESULTS = Path("out/results.h5")
DEFAULT_OUT = Path("out")
_D = IntegrationSettings()


class InputMismatch(ValueError):
    """The plate, CMG parameters or angles do not match the results file."""


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m pipelines.validate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--plate", type=Path, default=None,
                   help=f"plate HDF5 file (default: the one the couple run used, as recorded in --results; else {DEFAULT_PLATE})")
    p.add_argument("--results", type=Path, default=DEFAULT_RESULTS,
                   help=f"DSM results of python -m pipelines.couple (default {DEFAULT_RESULTS})")
    p.add_argument("--cmg", type=Path, help="CMG parameter TOML file (default: the parameters stored in --results)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a CMG parameter of --results (or of --cmg); a difference from the couple run stops "
                        "the job unless --allow-mismatch")
    p.add_argument("--angles", default=None,
                   help="gimbal angles in deg, 'start:stop:step' or a comma list; each must be in the results file "
                        "(default: all of them)")
    p.add_argument("--duration", type=float, default=_D.duration_s,
                   help=f"simulated time per run from rest [s] (default {_D.duration_s:g})")
    p.add_argument("--settle", type=float, default=_D.settle_s,
                   help=f"start-up time left out of the DFT record [s] (default {_D.settle_s:g})")
    p.add_argument("--window", choices=WINDOWS, default=_D.window,
                   help=f"window of the DFT at the spin frequency (default {_D.window}: Hann squared, side lobes 1/k^5; "
                        "hann with --duration 4 --settle 1 is the earlier setting)")
    p.add_argument("--step", type=float, default=_D.step_s,
                   help=f"fixed integration step [s], an integer fraction of 1/2048 s (default 2^-15 = {_D.step_s:.6g})")
    p.add_argument("--jobs", type=int, default=0, help="parallel processes (default: one per core, at most one per run; two runs per angle)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT}/)")
    p.add_argument("--allow-mismatch", action="store_true",
                   help="warn instead of stopping when the plate file or CMG parameters differ from the couple run")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--max-memory", metavar="SIZE", help="refuse to start if the estimated peak memory exceeds SIZE "
                   "(e.g. 4G; default: the memory available)")
    args = p.parse_args(argv)
    args.command_line = " ".join(["python -m pipelines.validate", *map(shlex.quote, sys.argv[1:] if argv is None else argv)])
    return args


def validation_params(args: argparse.Namespace, res: CoupleResults) -> cmg.CMGParams:
    """The CMG parameters: those of the couple run (stored in results.h5) unless --cmg; then --set on top."""
    toml = res.attrs.get("cmg_parameters_toml")
    if args.cmg is not None or not toml:
        params = cmg.CMGParams.load(args.cmg)
    else:
        params = cmg.CMGParams.from_toml_str(toml)
    overrides = parse_overrides(args.overrides, example="imbalance.static=2e-5")
    return params.with_overrides(overrides, source="--set") if overrides else params


def plate_path(args: argparse.Namespace, res: CoupleResults) -> Path:
    """--plate, else the plate file recorded in results.h5 (when it exists), else out/plate.h5."""
    if args.plate is not None:
        return args.plate
    if "plate_frf_file" in res.attrs:
        raise InputMismatch(f"'{args.results}' was computed from a measured plate FRF ({res.attrs['plate_frf_file']}); "
                            "the multibody validation needs the FE plate: rerun python -m pipelines.couple --plate ...")
    recorded = Path(res.attrs.get("plate_file", ""))
    return recorded if recorded.name and recorded.is_file() else DEFAULT_PLATE


def _check(ok: bool, message: str, allow: bool) -> None:
    if ok:
        return
    if not allow:
        raise InputMismatch(message + " (or pass --allow-mismatch)")
    print(f"warning: {message}", file=sys.stderr)


def check_inputs(params: cmg.CMGParams, plate_path: Path, res: CoupleResults, allow: bool, plate) -> None:
    """The multibody run must model what the DSM run computed."""
    toml = res.attrs.get("cmg_parameters_toml")
    if toml:
        dsm = cmg.CMGParams.from_toml_str(toml).to_dict()
        diff = [k for k, v in params.to_dict().items() if not np.isclose(v, dsm[k], rtol=1e-12, atol=0.0)]
        _check(not diff, f"CMG parameters differ from the couple run in {diff}: give the same --cmg/--set as "
                         "python -m pipelines.couple did", allow)
    _check(np.isclose(res.spin_speed_rpm, params.speed_rpm, rtol=1e-12),
           f"speed {params.speed_rpm:g} rpm, but the results file is at {res.spin_speed_rpm:g} rpm", allow)
    content, sha = res.attrs.get("plate_content_sha256"), res.attrs.get("plate_file_sha256")
    if content or sha:  # by content: an identical rebuild of the plate is accepted
        _check(content == plate.content_sha256 if content else sha == plate.file_sha256,
               f"plate file '{plate_path}' is not the one the couple run used ({res.attrs.get('plate_file', '?')}); "
               "rerun python -m pipelines.couple or pass --plate", allow)


def select_angles(text: str | None, available: np.ndarray) -> np.ndarray:
    """Indices into the results' angles for the requested ones (all if None)."""
    if text is None:
        return np.arange(available.size)
    wanted = parse_angles(text)
    idx = []
    for a in wanted:
        d = np.abs(((available - a) + 180.0) % 360.0 - 180.0)
        k = int(np.argmin(d))
        if d[k] > 1e-6:
            raise InputMismatch(f"--angles: {a:g} deg is not in the results file (angles: "
                                f"{', '.join(f'{v:g}' for v in available)}); rerun python -m pipelines.couple --angles ...")
        idx.append(k)
    return np.array(idx)


def _simulate(task: tuple) -> TimeHistory:
    params, theta_deg, plate, settings = task
    return simulate(params, np.deg2rad(theta_deg), plate, settings)


def run_all(params: cmg.CMGParams, theta_deg: np.ndarray, se: PlateSuperelement, settings: IntegrationSettings,
            jobs: int, quiet: bool) -> list[AngleResult]:
    """All angles, in the order given: the flexible-plate and the rigid-base run of every angle are
    separate tasks for ``jobs`` processes (so one angle also keeps two cores busy)."""
    tasks = [(params, float(t), plate, settings) for t in theta_deg for plate in (se, None)]
    bar = tqdm(total=len(tasks), desc="validate (multibody)", unit="run", disable=quiet)
    try:
        runs = []
        if jobs <= 1:
            for task in tasks:
                runs.append(_simulate(task))
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                for r in pool.map(_simulate, tasks):
                    runs.append(r)
                    bar.update()
    finally:
        bar.close()
    return [angle_result(params, float(t), runs[2 * k], runs[2 * k + 1], settings) for k, t in enumerate(theta_deg)]


def assemble(params: cmg.CMGParams, theta_deg: np.ndarray, runs: list[AngleResult], dsm: dict[str, np.ndarray],
             diagnostics: dict[str, np.ndarray], attrs: dict) -> ValidationResults:
    """Compare the multibody amplitudes with the DSM ones and collect the report."""
    comps = {
        "flexible/reaction_load": compare(np.array([r.flexible_load for r in runs]), dsm["flexible/reaction_load"]),
        "flexible/mount_accel": compare(np.array([r.flexible_accel for r in runs]), dsm["flexible/mount_accel"]),
        "rigid/reaction_load": compare(np.array([r.rigid_load for r in runs]), dsm["rigid/reaction_load"]),
    }
    joint = np.array([r.flexible_load for r in runs])
    plate_side = np.array([r.flexible_plate_load for r in runs])
    diagnostics = {
        **diagnostics,
        "spin_rate_deviation": np.array([r.spin_deviation for r in runs]),
        "joint_vs_superelement_load": np.abs(joint - plate_side).max(1) / np.abs(plate_side).max(1),
        "wall_s_flexible": np.array([r.wall_s["flexible"] for r in runs]),
        "wall_s_rigid": np.array([r.wall_s["rigid"] for r in runs]),
    }
    rec = runs[0].record
    attrs = {**attrs, "record_periods": rec.n_periods, "record_samples": rec.n_samples,
             "record_exact_fft_bin": str(rec.exact_bin)}
    return ValidationResults(theta_deg, float(params.speed_rpm), comps, diagnostics, attrs)


def run(args: argparse.Namespace, ready=None) -> tuple[ValidationResults, dict[str, float]]:
    """The whole validation (no files written); returns the results and timings [s].

    ``ready()`` is called once the inputs are read and checked, before the multibody runs."""
    t: dict[str, float] = {}
    t0 = time.perf_counter()
    version = exudyn_version()
    resources.set_budget(resources.parse_bytes(args.max_memory) if args.max_memory else None)
    settings = IntegrationSettings(step_s=args.step, duration_s=args.duration, settle_s=args.settle,
                                   window=args.window)
    res = read_results(args.results)
    if res.n_cmgs != 1:
        raise ValueError(f"--results '{args.results}' holds {res.n_cmgs} CMGs (a cluster run); the time-domain "
                         "validation checks a one-CMG run of python -m pipelines.couple (the cluster path is checked "
                         "against a two-CMG multibody model: docs/cluster.md)")
    params = validation_params(args, res)
    if not params.spin_rad_s > 0:
        raise ValueError("speed_rpm must be > 0: the validation looks at the spin frequency")
    n_samples = int(round(settings.n_steps * settings.step_s * settings.sample_rate_hz))
    resources.check(estimate.validate_run(n_samples, args.jobs if args.jobs > 0 else os.cpu_count() or 1,
                                          os.cpu_count() or 1),
                    {"multibody runs": f"shorten the record (--duration {args.duration:g} s: {n_samples} samples "
                                       "per run) or run fewer processes (--jobs)"})
    select_record(np.arange(n_samples + 1) / settings.sample_rate_hz, params.spin_rad_s, settings.settle_s)
    plate_file = plate_path(args, res)
    plate = read_plate(plate_file)
    check_inputs(params, plate_file, res, args.allow_mismatch, plate)
    idx = select_angles(args.angles, np.asarray(res.gimbal_angle_deg, dtype=float))
    theta_deg = np.asarray(res.gimbal_angle_deg, dtype=float)[idx]
    d = res.datasets
    dsm = {
        "flexible/reaction_load": res.one("flexible/reaction_load_fundamental")[idx],
        "flexible/mount_accel": res.one("flexible/mount_accel_fundamental")[idx],
        "rigid/reaction_load": res.one("rigid/reaction_load_fundamental")[idx],
    }
    w = params.spin_rad_s
    se = plate_superelement(plate, w)
    h_dsm = plate.receptance([w / (2 * np.pi)])[0, :6, :6]
    h_se = se.mount_receptance([w])[0, :6, :6]
    ref = frequency_domain_reference(params, np.deg2rad(theta_deg), h_dsm)
    own = {"flexible/reaction_load": ref.flexible_load, "flexible/mount_accel": ref.flexible_accel,
           "rigid/reaction_load": ref.rigid_load}
    diagnostics = {
        f"results_vs_direct_solve_{k.replace('/', '_')}": np.abs(dsm[k] - own[k]).max(1) / np.abs(own[k]).max(1)
        for k in dsm
    }
    attrs = {
        "exudyn_version": version,
        "settings": (f"step {settings.step_s:.9g} s, duration {settings.duration_s:g} s, settle {settings.settle_s:g} s, "
                     f"sampling {settings.sample_rate_hz:g} Hz, generalized-alpha rho_inf {settings.spectral_radius:g}, "
                     f"{settings.window} windowed DFT at W over an integer number of spin periods, free spin (no drive)"),
        "plate_damping": se.damping_note,
        "plate_modes": f"{se.n_modes} fixed-interface modes, {se.n_mounts} mount(s)",
        "superelement_vs_dsm_receptance_at_W": float(np.abs(h_se - h_dsm).max() / np.abs(h_dsm).max()),
        "cmg_parameters_toml": params.to_toml_str(),
        "plate_file": str(plate_file.resolve()),
        "plate_file_sha256": plate.file_sha256,
        "plate_content_sha256": plate.content_sha256,
        "results_file": str(args.results.resolve()),
        "results_file_sha256": file_sha256(args.results),
        "command_line": args.command_line,
    }
    t["prepare"] = time.perf_counter() - t0
    if ready is not None:
        ready()

    t0 = time.perf_counter()
    jobs = args.jobs if args.jobs > 0 else min(os.cpu_count() or 1, 2 * len(theta_deg))
    runs = run_all(params, theta_deg, se, settings, jobs, args.quiet)
    t["multibody"] = time.perf_counter() - t0
    out = assemble(params, theta_deg, runs, dsm, diagnostics, attrs)
    out.attrs["jobs"] = jobs
    return out, t


def write_outputs(args: argparse.Namespace, res: ValidationResults, oset: OutputSet) -> list[Path]:
    """Write every output into the staging folder of ``oset``; the caller publishes."""
    written = [write_validation_h5(oset / "validation.h5", res), write_csv(oset / "validation.csv", res)]
    if not args.no_plots:
        hz = res.spin_speed_rpm / 60
        written.append(plot_versus_angle(
            oset / "fig16_mount_accel_validation.png", res, ["flexible/mount_accel"],
            f"Mount acceleration at {hz:g} Hz vs gimbal angle: DSM vs multibody (Fig. 16)"))
        written.append(plot_versus_angle(
            oset / "validation_loads.png", res, ["flexible/reaction_load", "rigid/reaction_load"],
            f"Reaction loads at {hz:g} Hz vs gimbal angle: DSM vs multibody, flexible plate and rigid base"))
    return written


@guarded_main
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    t_start = time.perf_counter()
    try:
        with OutputSet(args.out, "validation") as oset:
            res, timings = run(args, ready=oset.prepare)
            t0 = time.perf_counter()
            write_outputs(args, res, oset)
            written = oset.publish()
            timings["write"] = time.perf_counter() - t0
    except (ImportError, PlateFileError, InputMismatch, ValueError, KeyError, TypeError, FileNotFoundError,
            RuntimeError) as exc:
        return exit_bad_input(exc)
    timings["total"] = time.perf_counter() - t_start
    print(summary_text(res))
    dg = res.diagnostics
    print(f"\nchecks: spin-rate deviation <= {dg['spin_rate_deviation'].max():.2e}; joint vs superelement plate load "
          f"<= {dg['joint_vs_superelement_load'].max():.2e}; superelement vs DSM plate receptance at W "
          f"{res.attrs['superelement_vs_dsm_receptance_at_W']:.2e}; results.h5 vs direct solve "
          f"<= {max(v.max() for k, v in dg.items() if k.startswith('results_vs')):.2e}")
    print(f"{len(res.gimbal_angle_deg)} angles x 2 runs, {res.attrs['settings']}; {res.attrs['jobs']} process(es)")
    print("wall time [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in timings.items())
          + f" (integration per run: flexible {dg['wall_s_flexible'].mean():.1f}, rigid {dg['wall_s_rigid'].mean():.1f})")
    print("written: " + ", ".join(str(w) for w in written))
    if not res.passed():
        print("validation FAILED: some significant component is off by 1 % or more", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

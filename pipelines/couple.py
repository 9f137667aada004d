"""Couple the CMG with the plate: ``python -m pipelines.couple``.

Reads the plate file (default ``out/plate.h5``, from ``python -m
pipelines.build_plate``), or a measured/third-party 6x6 driving-point FRF of
the plate from a UFF 58 file (``--plate-frf FILE.uff``), and the CMG
parameters (defaults, ``--cmg FILE.toml``, ``--set key=value``), assembles
flywheel-gimbal + gimbal bearings/servo (rotated by the gimbal angle) +
bracket + plate by frequency-based substructuring, and writes
``out/results.h5``, Table 5 (``out/table5.csv``), the traditional-method
errors (``out/traditional_error.csv``) and figures (``--uff``: UFF 58 files of
the transfers too).

Plate files: one built by another software version stops the job (rebuild it,
or ``--allow-stale``); one built from a non-default configuration is used as
it is, and the job prints how its configuration differs from the defaults.
"""

from __future__ import annotations

import os
import sys

from common.timeline import mark

mark("couple: import started")


if __name__ == "__main__":  # the command, not an import: before NumPy and the analysis modules load
    # Every linear-algebra call of this job is tiny (6x6 to 30x30 stacks): extra OpenBLAS threads only spin
    # (about 0.7 s of CPU on the defaults, taken from the figure workers on two cores). A user's setting wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import shlex
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

import cmg
from analysis import grid
from analysis import run as analysis
from analysis.model import Model
from analysis.sources import single_cmg
from analysis.structure import Structure
from common import resources
from common.cli import exit_bad_input, parse_angles, parse_overrides
from common.outputs import OutputSet, fault_point, guarded_main
from common.plotting import FigureWriter
from common.quantities import ACCEL_LABELS, ACCEL_UNITS, GIMBAL_INPUT_LABELS, LOAD_LABELS, LOAD_UNITS
from fem.plate_file import PlateFileError

from . import couple_report as report
from . import estimate
from . import uff
from .results_file import COMPRESSIONS, DEFAULT_COMPRESSION, CoupleResults, write_results

DEFAULT_PLATE = Path("out/plate.h5")
DEFAULT_OUT = Path("out")
DEFAULT_ANGLES = "0:360:30"
PROG = "python -m pipelines.couple"

__all__ = ["main", "run", "write_outputs", "parse_args", "single_model"]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--plate", type=Path, default=None, help=f"plate HDF5 file (default {DEFAULT_PLATE})")
    src.add_argument("--plate-frf", type=Path, default=None, metavar="FILE.uff",
                     help="couple a measured or third-party 6x6 driving-point plate FRF (UFF 58: receptance, "
                          "mobility or accelerance, units from the UFF 164 record) instead of the FE plate")
    p.add_argument("--plate-frf-node", type=int, default=None, metavar="N",
                   help="driving-point node of --plate-frf when the file has several")
    p.add_argument("--mount", default=None, metavar="NAME",
                   help="mount of the plate file that carries the CMG (needed when the plate has several mounts)")
    p.add_argument("--gimbal-azimuth", type=float, default=90.0, metavar="DEG",
                   help="azimuth of the gimbal axis in the plate plane from plate x, deg (default 90: along plate y, "
                        "R_0 = I); loads and motions stay in plate axes")
    p.add_argument("--wedge-tilt", type=float, default=0.0, metavar="DEG",
                   help="elevation of the gimbal axis above the plate, deg, in (-90, 90) (default 0)")
    p.add_argument("--cmg", type=Path, help="CMG parameter TOML file (keys as in cmg/defaults.toml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a CMG parameter, e.g. --set speed_rpm=8000 --set imbalance.static=2e-5")
    p.add_argument("--angles", default=None,
                   help="gimbal angles in deg: 'start:stop:step' (stop excluded) or a comma list (default 0:360:30); "
                        "with --cluster: offsets added to every CMG's operating angle (default 0: the operating "
                        "configuration)")
    p.add_argument("--sweep", default="0:10000:10",
                   help="1x-order speed sweep in rpm, 'start:stop:step' (stop included; 0 rpm skipped), default 0:10000:10")
    p.add_argument("--plot-angle", type=float, default=0.0,
                   help="gimbal angle (deg) of the transfer and sweep plots and UFF files: one of --angles (default 0)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default out/)")
    p.add_argument("--uff", action="store_true",
                   help="also write the transfer functions at --plot-angle as UFF 58 files, one per family")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--compress", choices=sorted(COMPRESSIONS), default=DEFAULT_COMPRESSION,
                   help=f"filter of the large datasets in results.h5 (default {DEFAULT_COMPRESSION}: fastest, "
                        "about 103 MB on the defaults; gzip: about 69 MB, readable by every HDF5 tool, about "
                        "1.5x the write time; lzf: about 78 MB, slower than gzip, needs h5py or a plugin)")
    p.add_argument("--allow-stale", action="store_true", help="use a plate file built by another software version")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--max-memory", metavar="SIZE", help="refuse to start if the estimated peak memory exceeds SIZE "
                   "(e.g. 4G; default: the memory available)")
    p.add_argument("--cluster", type=Path, default=None,
                   help="several CMGs on one panel: a cluster TOML file (docs/cluster.md); writes the cluster results")
    from .disturbance_couple import HELP as disturbance_help

    p.add_argument("--disturbance", type=Path, default=None, metavar="FILE.toml", help=disturbance_help)
    p.add_argument("--isolator", type=Path, default=None, metavar="FILE.toml",
                   help="an isolator between the CMG bracket and the mount (docs/isolators.md); loads and accelerations "
                        "stay those of the plate at the mount, the rigid-base loads those of the CMG on its isolator")
    args = p.parse_args(argv)
    args.command_line = " ".join([PROG, *map(shlex.quote, sys.argv[1:] if argv is None else argv)])
    return args


def parse_sweep(text: str) -> np.ndarray:
    """Wheel speeds (rpm) from 'start:stop:step' (stop included), without 0 rpm."""
    try:
        a, b, s = (float(v) for v in text.split(":"))
        if not (np.isfinite([a, b, s]).all() and s > 0 and b > a >= 0):
            raise ValueError
    except ValueError:
        raise ValueError(f"--sweep '{text}': expected 'start:stop:step' in rpm with 0 <= start < stop, step > 0 "
                         "(finite numbers)")
    rpm = a + s * np.arange(int(np.floor((b - a) / s + 1e-9)) + 1)
    if not np.any(rpm > 0):
        raise ValueError(f"--sweep '{text}': no speed above 0 rpm (the step is larger than the range); "
                         "expected 'start:stop:step' in rpm with step <= stop - start")
    return rpm[rpm > 0]


def load_params(args: argparse.Namespace) -> cmg.CMGParams:
    """The CMG parameters of ``--cmg`` (or the defaults) with the ``--set`` overrides."""
    return cmg.CMGParams.load(args.cmg, parse_overrides(args.overrides))


def plot_index(theta_deg: np.ndarray, plot_angle_deg: float) -> int:
    """Index of ``plot_angle_deg`` among the analysed angles (modulo 360); ValueError if it is not one of them."""
    d = np.abs(((np.asarray(theta_deg, dtype=float) - plot_angle_deg) + 180) % 360 - 180)
    k = int(np.argmin(d))
    if d[k] > 1e-6:
        raise ValueError(f"--plot-angle {plot_angle_deg:g}: not one of the analysed gimbal angles "
                         f"({', '.join(f'{v:g}' for v in theta_deg)} deg); choose one or add it to --angles")
    return k


def single_model(args: argparse.Namespace, params: cmg.CMGParams) -> Model:
    """The one-CMG model of a command line: the structure (``--plate`` or ``--plate-frf``) and the CMG on
    ``--mount`` (required when the plate has several), oriented by ``--gimbal-azimuth``/``--wedge-tilt``."""
    for opt, v in (("--gimbal-azimuth", args.gimbal_azimuth), ("--wedge-tilt", args.wedge_tilt)):
        if not np.isfinite(v) or abs(v) > 360.0:
            raise ValueError(f"{opt} {v:g}: expected an angle in deg within -360 .. 360")
    if not -90.0 < args.wedge_tilt < 90.0:
        raise ValueError(f"--wedge-tilt {args.wedge_tilt:g}: expected an angle in (-90, 90) deg")
    if args.plate_frf is not None:
        structure = Structure.from_uff(args.plate_frf, args.plate_frf_node)
    else:
        if args.plate_frf_node is not None:
            raise ValueError("--plate-frf-node needs --plate-frf")
        structure = Structure.from_plate_file(args.plate or DEFAULT_PLATE, args.allow_stale)
    names = structure.mount_names
    mount = args.mount
    if mount is None:
        if len(names) > 1:
            raise ValueError(f"--mount: the plate has {len(names)} mounts ({', '.join(names)}); "
                             "choose the one that carries the CMG, e.g. --mount " + names[0])
        mount = names[0]
    elif mount not in names:
        raise ValueError(f"--mount '{mount}': not a mount of the plate (its mounts: {', '.join(names)})")
    return Model([single_cmg(params, mount, azimuth_deg=args.gimbal_azimuth, tilt_deg=args.wedge_tilt)],
                 structure, field="--mount")


def check_model_range(plate: Structure, spin_hz: float, rpm: np.ndarray) -> None:
    """An FE plate model is valid up to the top of its FRF grid (its modes are selected for it): refuse a spin
    frequency above it, warn when the speed sweep goes beyond."""
    if plate.fe is None:
        return
    top = float(np.max(plate.frequency_hz))
    if spin_hz > top:
        raise ValueError(f"speed_rpm: the spin frequency {spin_hz:g} Hz is above the range of the plate model "
                         f"(0-{top:g} Hz, its frequency grid); use speed_rpm <= {60 * top:g} or rebuild the plate "
                         "with a higher frequency.stop_hz")
    if rpm.size and rpm.max() / 60 > top:
        print(f"warning: --sweep reaches {rpm.max():g} rpm ({rpm.max() / 60:g} Hz), above the plate model's range "
              f"0-{top:g} Hz: those sweep points extrapolate the modal model", file=sys.stderr)


def run(args: argparse.Namespace, ready=None, partial=None) -> tuple[CoupleResults, dict[str, float], dict]:
    """The analysis (no files written); returns results, timings and report tables (with ``notes``).

    ``ready(output_bytes)`` is called once the inputs are read and checked, before the computation;
    ``partial(results)`` after each step with the results so far (the figures whose data is complete can
    start while the rest is computed)."""
    t: dict[str, float] = {}
    t0 = time.perf_counter()
    resources.set_budget(resources.parse_bytes(args.max_memory) if args.max_memory else None)
    params = load_params(args)
    theta_deg = parse_angles(args.angles if args.angles is not None else DEFAULT_ANGLES)
    rpm = parse_sweep(args.sweep)
    plot_index(theta_deg, args.plot_angle)
    model = single_model(args, params)
    iso_attrs = {}
    if getattr(args, "isolator", None) is not None:
        from .couple_isolator import isolated_model

        model, iso_attrs = isolated_model(model, args.isolator)
    plate = model.structure
    W = params.spin_rad_s
    plate.check_range(np.array([W / (2 * np.pi)]), f"the spin frequency at {params.speed_rpm:g} rpm", "--set speed_rpm")
    plate.check_range(rpm / 60, f"the speed sweep {rpm[0]:g}-{rpm[-1]:g} rpm", "--sweep")
    check_model_range(plate, W / (2 * np.pi), rpm)
    theta = analysis.configurations(model, theta_deg)  # [T, 1]
    freq = plate.frequency_hz
    est = estimate.couple_run(len(theta), len(freq), len(rpm), Path(plate.source).stat().st_size, plate.n_points)
    resources.check(est, estimate.couple_knobs())
    t["read"] = time.perf_counter() - t0
    mark("couple: inputs read")
    if ready is not None:
        ready(est.output_bytes)

    src = model.sources[0]
    attrs = {
        "cmg_parameters_toml": params.to_toml_str(),
        **plate.attrs,
        "command_line": args.command_line,
        "mount": src.mount,
        **iso_attrs,
        "zero_hz": ("0 Hz excluded from frequency_hz: the free flywheel spin axis has no static receptance"
                    if plate.has_zero_hz else "the plate grid has no 0 Hz point"),
    }
    datasets: dict[str, np.ndarray] = {"gimbal_angle_deg": theta_deg, **grid.cmg_table(model),
                                       **(grid.point_table(model) if plate.n_points else {})}
    res = CoupleResults(datasets, attrs)  # filled step by step
    # the cheap steps first, the largest figure's (the speed sweep) first: their figures render while the
    # transfer functions are computed
    steps = ["speed sweep", "fundamental", "transfer functions"] + (["coupled modes"] if plate.fe is not None else [])
    bar = tqdm(total=len(steps), desc="couple", disable=args.quiet, unit="step")

    def done(key: str, started: float) -> float:
        """Step ``key`` finished: its time, the bar, the partial results; returns the next step's start."""
        t[key] = time.perf_counter() - started
        mark(f"couple: {key} computed")
        bar.update()
        if bar.n < len(steps):
            bar.set_postfix_str(steps[bar.n])
        if partial is not None:
            partial(res)
        return time.perf_counter()

    bar.set_postfix_str(steps[0])
    t0 = time.perf_counter()
    datasets.update(grid.speed_sweep(model, theta, rpm))
    t0 = done("speed_sweep", t0)
    datasets.update(grid.fundamentals(model, theta))
    t0 = done("fundamental", t0)
    datasets.update(grid.transfers(model, theta))
    t0 = done("transfers", t0)
    if plate.fe is not None:
        datasets.update(grid.coupled_modes(model, theta))
        done("coupled_modes", t0)
    bar.close()

    flex_load, rigid_load = res.one("flexible/reaction_load_fundamental"), res.one("rigid/reaction_load_fundamental")
    flex_acc, trad_acc = res.one("flexible/mount_accel_fundamental"), res.one("traditional/mount_accel_fundamental")
    tables = {"table5": report.table5(flex_load, rigid_load), "traditional": report.traditional_errors(flex_acc, trad_acc),
              "points": (report.point_table(res, plot_index(theta_deg, args.plot_angle)) if plate.n_points else None),
              "notes": plate.notes, "has_zero_hz": plate.has_zero_hz, "memory_estimate": est.summary()}
    return res, t, tables


FRAMES = "response: plate axes at the mount point; reference: flywheel COM, gimbal frame g"


def uff_families(res: CoupleResults, k: int) -> dict[str, list[str]]:
    """UFF 58 records per transfer family at angle index ``k``: file stem -> records."""
    th = res.gimbal_angle_deg[k]
    inputs = list(GIMBAL_INPUT_LABELS)
    common_ = dict(reference=("flywheel", uff.NODES["flywheel"]), den_spec=13, input_names=inputs,
                   frames=f"{FRAMES} at gimbal angle {th:g} deg")
    fams = {
        "flexible_load": (res.one("flexible/load_transfer")[k], ("mount", uff.NODES["mount"]), 9, 1, LOAD_LABELS,
                          "load by the CMG on the flexible plate per unit flywheel load"),
        "flexible_accel": (res.one("flexible/accel_transfer")[k], ("mount", uff.NODES["mount"]), 12, 2, ACCEL_LABELS,
                           "mount acceleration on the flexible plate per unit flywheel load"),
        "rigid_load": (res.one("rigid/load_transfer")[k], ("rigid_base", uff.NODES["rigid_base"]), 9, 3, LOAD_LABELS,
                       "load by the CMG on the rigid base per unit flywheel load"),
    }
    return {
        f"transfers_theta{th:g}_{name}": uff.frf_records(
            res.frequency_hz, H, response=rsp, num_spec=spec, load_case=case, first_id=100 * case + 1,
            title=f"{name.replace('_', ' ')}", comment=f"{what}, {res.spin_speed_rpm:g} rpm"[:80],
            output_names=outs, **common_)
        for name, (H, rsp, spec, case, outs, what) in fams.items()
    }


def figure_jobs(res: CoupleResults, out: Path, k: int) -> list[tuple]:
    """(function, args) of every figure whose data is in ``res`` so far (``args[0]``: its path); ``k`` the
    plot-angle index. Largest first (the 12-panel speed sweep): two workers then finish together."""
    d, th = res.datasets, res.gimbal_angle_deg
    jobs: list[tuple] = []
    if "speed_sweep/flexible_load" in d:
        jobs.append((report.plot_speed_sweep, (
            out / f"speed_sweep_theta{th[k]:g}.png", d["speed_sweep/rpm"],
            {"flexible plate": res.one("speed_sweep/flexible_load")[k], "rigid base": res.one("speed_sweep/rigid_load")[k]},
            {"flexible plate": res.one("speed_sweep/flexible_accel")[k]},
            f"1x order sweep at gimbal angle {th[k]:g} deg: reaction loads and mount acceleration", res.spin_speed_rpm)))
    if "flexible/reaction_load_fundamental" in d:
        jobs.append((report.plot_versus_angle, (
            out / "fig15_reaction_loads.png", th,
            {"flexible plate": res.one("flexible/reaction_load_fundamental"),
             "rigid base": res.one("rigid/reaction_load_fundamental")},
            LOAD_LABELS, LOAD_UNITS,
            f"Reaction loads at the {res.spin_speed_rpm / 60:g} Hz fundamental vs gimbal angle (Fig. 15)")))
        jobs.append((report.plot_versus_angle, (
            out / "mount_accel_vs_angle.png", th,
            {"coupled (DSM)": res.one("flexible/mount_accel_fundamental"),
             "traditional": res.one("traditional/mount_accel_fundamental")},
            ACCEL_LABELS, ACCEL_UNITS,
            "Mount acceleration at the fundamental: coupled vs traditional (rigid-base loads on the bare plate)")))
    if "flexible/load_transfer" in d:
        for name, key, labels, units in (("load", "load_transfer", LOAD_LABELS, LOAD_UNITS),
                                         ("accel", "accel_transfer", ACCEL_LABELS, ACCEL_UNITS)):
            curves = {"flexible plate": res.one(f"flexible/{key}")[k][:, :, 0]}
            if name == "load":
                curves["rigid base"] = res.one("rigid/load_transfer")[k][:, :, 0]
            jobs.append((report.plot_transfers, (
                out / f"{name}_transfer_theta{th[k]:g}.png", res.frequency_hz, curves, labels, units,
                f"{name} transfer functions at gimbal angle {th[k]:g} deg (input: unit Fx at the flywheel COM, frame g)",
                "Fx_g")))
    return jobs


class FigureFeed:
    """Hands each figure to the ``writer``'s workers once, as soon as `figure_jobs` has its data.

    Call it with the results after each analysis step (``run(..., partial=feed)``) and once more at the end."""

    def __init__(self, writer: FigureWriter, out, plot_angle_deg: float):
        self.writer, self.out, self.plot_angle_deg = writer, out, plot_angle_deg
        self.sent: set[str] = set()

    def __call__(self, res: CoupleResults) -> None:
        k = plot_index(res.gimbal_angle_deg, self.plot_angle_deg)
        for func, fargs in figure_jobs(res, self.out, k):
            name = Path(fargs[0]).name
            if name not in self.sent:
                self.writer.submit(func, *fargs)
                self.sent.add(name)


def write_outputs(args: argparse.Namespace, res: CoupleResults, tables: dict, oset: OutputSet,
                  figures: FigureWriter | None = None, bar=None, feed: FigureFeed | None = None) -> list[Path]:
    """Every output into the staging folder of ``oset`` (``oset / name``; the caller publishes); the figures
    render in ``figures``' worker processes while the rest is written (``feed``: the one that already
    submitted some of them during the analysis)."""
    out = oset
    k = plot_index(res.gimbal_angle_deg, args.plot_angle)
    step = bar.update if bar is not None else (lambda: None)
    if not args.no_plots:
        if feed is None:
            feed = FigureFeed(figures or FigureWriter(workers=1), out, args.plot_angle)
        feed(res)
    if bar is not None:
        bar.set_postfix_str("results.h5")
    hasher = oset.image_hasher("results.h5") if isinstance(oset, OutputSet) else None
    written = [write_results(out / "results.h5", res, getattr(args, "compress", DEFAULT_COMPRESSION), hasher)]
    mark("couple: results.h5 written")
    if isinstance(oset, OutputSet):
        oset.digest_in_background("results.h5")  # overlaps the figures still rendering
    step()
    written.append(report.write_csv(out / "table5.csv", tables["table5"]))
    written.append(report.write_csv(out / "traditional_error.csv", tables["traditional"]))
    if args.uff:
        for stem, records in uff_families(res, k).items():
            written.append(uff.write_uff(out / f"{stem}.uff", records))
    step()
    if not args.no_plots:
        if bar is not None:
            bar.set_postfix_str("figures")
        written += feed.writer.wait()
        mark("couple: figures written")
        step()
    return written


@guarded_main
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.isolator is not None and (args.cluster is not None or args.disturbance is not None):
        return exit_bad_input(ValueError("--isolator is for the single CMG: with --cluster give each CMG its isolator "
                                         "in the cluster file ([[cmg]] isolator = FILE, docs/isolators.md); "
                                         "--disturbance with --isolator is not supported"))
    if args.cluster is not None:
        single_only = [opt for opt, given in (
            ("--plate-frf", args.plate_frf is not None), ("--plate-frf-node", args.plate_frf_node is not None),
            ("--mount", args.mount is not None), ("--gimbal-azimuth", args.gimbal_azimuth != 90.0),
            ("--wedge-tilt", args.wedge_tilt != 0.0), ("--cmg", args.cmg is not None), ("--set", bool(args.overrides)),
            ("--plot-angle", args.plot_angle != 0.0), ("--uff", args.uff)) if given]
        if single_only:
            return exit_bad_input(ValueError(
                f"{', '.join(single_only)}: for the single CMG; with --cluster each CMG's mount, orientation, "
                "parameters and speed are given in the cluster file (docs/cluster.md)"))
    if args.cluster is not None and args.disturbance is not None:
        return exit_bad_input(ValueError("--disturbance with --cluster is not supported yet: run python -m "
                                         "pipelines.disturbance run for one CMG (docs/disturbance.md)"))
    if args.cluster is not None:
        from .cluster_run import run_cluster

        return run_cluster(args)
    mark("couple: main")
    t_start = time.perf_counter()
    figures: FigureWriter | None = None
    feed: FigureFeed | None = None
    try:
        with OutputSet(args.out, "couple") as oset:

            def ready(output_bytes: int) -> None:
                """The inputs are read and checked: prepare (check, lock) the output folder, then fork the figure
                workers (no lock inherited; a bad input costs no worker start-up)."""
                nonlocal figures, feed
                oset.prepare(output_bytes)
                if not args.no_plots:
                    figures = FigureWriter()
                    feed = FigureFeed(figures, oset, args.plot_angle)

            try:
                from .disturbance_couple import check_disturbance, couple_disturbance

                wheel = check_disturbance(args) if args.disturbance is not None else None  # bad file: stop first
                res, timings, tables = run(args, ready=ready, partial=lambda r: feed(r) if feed is not None else None)
                fault_point("computed")
                t0 = time.perf_counter()
                n = 2 + (0 if args.no_plots else 1)
                with tqdm(total=n, desc="write", disable=args.quiet, unit="step") as bar:
                    write_outputs(args, res, tables, oset, figures, bar, feed)
                wheel_text = couple_disturbance(args, oset, wheel)[1] if wheel is not None else ""
                written = oset.publish()
                mark("couple: published")
                timings["write"] = time.perf_counter() - t0
            finally:
                if figures is not None:
                    figures.close()  # before the set is published or cleaned up
    except (PlateFileError, ValueError, KeyError, TypeError, FileNotFoundError, ImportError) as exc:
        return exit_bad_input(exc)
    timings["total"] = time.perf_counter() - t_start
    for note in tables["notes"]:
        print(note, file=sys.stderr if note.startswith("warning:") else sys.stdout)
    print(report.format_table(tables["table5"], f"Table 5: reaction-load amplitudes at {res.spin_speed_rpm / 60:g} Hz, "
                                                  f"mean over {len(res.gimbal_angle_deg)} gimbal angles"))
    print()
    print(report.format_table(tables["traditional"], "Traditional method (rigid-base loads on the bare plate FRF) vs "
                                                     "coupled, errors in %:\n  " + report.MEAN_ERROR + "\n  "
                                                     + report.MAX_ERROR))
    if tables["points"] is not None:
        print()
        print(report.format_table(tables["points"], f"Response points at the {res.spin_speed_rpm / 60:g} Hz fundamental "
                                                    f"(|a|, |theta| at gimbal angle {args.plot_angle:g} deg; max over "
                                                    f"{len(res.gimbal_angle_deg)} angles):"))
    k = plot_index(res.gimbal_angle_deg, args.plot_angle)
    if "flexible/natural_frequency_hz" in res.datasets:
        fn, zr = res.datasets["flexible/natural_frequency_hz"], res.datasets["flexible/damping_ratio"]
        print(f"\ncoupled CMG-plate modes at {res.spin_speed_rpm:g} rpm, gimbal angle {res.gimbal_angle_deg[k]:g} deg: "
              + ", ".join(f"{f:.2f} Hz (zeta {z:.1e})" for f, z in zip(fn[k], zr[k]) if np.isfinite(f)))
    p = res.datasets["flexible/power_into_plate"][:, 0]
    print(f"\npower into the plate at the fundamental: {p.min():.3e} .. {p.max():.3e} W"
          + (" (all >= 0)" if p.min() >= 0 else " (NEGATIVE somewhere: the plate FRF is not passive)"))
    print(f"{len(res.gimbal_angle_deg)} angles x {len(res.frequency_hz)} frequencies"
          + (" (0 Hz skipped)" if tables["has_zero_hz"] else "")
          + f", speed sweep {len(res.datasets['speed_sweep/rpm'])} speeds")
    print(tables["memory_estimate"] + f"; measured peak {resources.fmt_bytes(resources.peak_rss_bytes())}")
    print("wall time [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in timings.items()))
    if wheel_text:
        print("\n" + wheel_text)
    print("written: " + ", ".join(str(w) for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())

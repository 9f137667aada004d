"""The cluster job: ``python -m pipelines.couple --cluster FILE.toml``.

Reads the cluster file (``pipelines.cluster_config``) and the plate file (``--plate``,
else the cluster file's ``plate``, else ``out/plate.h5``), couples all CMGs and the
plate at the 1x line of every wheel speed, and writes ``<out>/results.h5`` (the one layout of every coupled
run, ``pipelines.results_file``), ``<out>/cluster_jitter.csv``, ``<out>/cluster_harmonics.csv`` (every harmonic
line of every CMG's ``disturbance`` at the operating configuration) and the figures; the datasets come from
`analysis.jitter` and `analysis.grid` (the command only parses, checks, publishes and prints).
``--angles`` are gimbal-angle offsets added to every CMG's operating angle (default ``0``: the operating
configuration) for the fundamentals, the transfers, the speed sweep and the coupled modes.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from analysis import grid, jitter
from analysis import run
from analysis.envelope import memory_bytes
from analysis.model import Model
from analysis.structure import Structure
from common import resources
from common.cli import exit_bad_input, parse_angles
from common.outputs import OutputSet, fault_point
from common.plotting import FigureWriter
from fem.plate_file import PlateFileError

from . import cluster_report as report
from .cluster_config import Cluster, ClusterError, load_cluster
from .results_file import CoupleResults, write_results

DEFAULT_PLATE = Path("out/plate.h5")


def check_envelope_memory(n_cmgs: int, n_angles: int, n_points: int, n_lines: int = 1,
                          memory_limit: int | None = None) -> None:
    """Refuse (``ClusterError`` stating the estimate) an envelope grid beyond ``memory_limit``
    (default: half the available memory), before anything is allocated."""
    from common.resources import available_bytes

    need = memory_bytes(n_cmgs, n_angles, n_points, n_lines)
    limit = available_bytes() // 2 if memory_limit is None else memory_limit
    if need > limit:
        raise ClusterError(
            f"envelope_angles = {n_angles}: {n_angles}^{n_cmgs} = {n_angles**n_cmgs:,} gimbal configurations need "
            f"about {need / 2**30:.2f} GiB, more than the {limit / 2**30:.2f} GiB allowed (half the available "
            "memory); use fewer envelope_angles")


def analyse(cluster: Cluster, plate, memory_limit: int | None = None, transfers: bool = False,
            sweep_rpm: np.ndarray | None = None, angles_deg=(0.0,), modes: bool = False
            ) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Every dataset of the results file (``results_file.VARS``) and wall times (s) for the cluster's CMGs on
    ``plate`` (a `analysis.structure.Structure` or a ``fem.plate_file.PlateData``), after the checks (mounts,
    response points, the envelope grid's memory against ``memory_limit``): `analysis.jitter.assemble`, and the
    fundamentals over the gimbal-angle grid ``angles_deg`` [T] (offsets from the operating angles, deg) with
    ``transfers`` (over the plate's frequency grid), ``sweep_rpm`` [S] (the 1x order sweep) and ``modes``
    (the coupled modes) if asked (`analysis.grid`)."""
    structure = plate if isinstance(plate, Structure) else Structure.from_plate(plate)
    model = checked_model(cluster, structure)
    check_envelope_memory(model.n, cluster.envelope_angles, structure.n_points, len(model.speed_lines()), memory_limit)
    d, t = jitter.assemble(model, cluster.envelope_angles, cluster.disturbances)
    offsets = np.atleast_1d(np.asarray(angles_deg, dtype=float))
    theta = run.configurations(model, offsets)
    steps = [("fundamentals", grid.fundamentals)]
    if transfers:
        steps.append(("transfers", grid.transfers))
    if sweep_rpm is not None and len(sweep_rpm):
        steps.append(("speed_sweep", lambda m, th: grid.speed_sweep(m, th, sweep_rpm)))
    if modes:
        steps.append(("coupled_modes", grid.coupled_modes))
    d["gimbal_angle_deg"] = offsets
    for name, step in steps:
        t0 = time.perf_counter()
        d.update(step(model, theta))
        t[name] = time.perf_counter() - t0
    return d, t


def cluster_model(args) -> tuple[Cluster, Model, Path]:
    """The cluster file of ``--cluster`` on its plate (``--plate``, else the file's ``plate``, else
    ``out/plate.h5``), checked: mounts, response points."""
    cluster = load_cluster(args.cluster)
    plate_path = Path(args.plate or cluster.plate or DEFAULT_PLATE)
    return cluster, checked_model(cluster, Structure.from_plate_file(plate_path, args.allow_stale)), plate_path


def checked_model(cluster: Cluster, structure: Structure) -> Model:
    """The cluster's CMGs on ``structure``: every CMG on a mount of it, one per mount, and response points."""
    try:
        model = Model(cluster.cmgs, structure, isolators=cluster.isolators)
    except ValueError as exc:
        raise ClusterError(str(exc)) from None
    if not structure.n_points:
        raise ClusterError(f"plate file '{structure.source}' has no response points: add [[response_points]] to its "
                           "configuration (see docs/cluster.md) and rebuild it with python -m pipelines.build_plate")
    return model


def harmonic_rows(d: dict[str, np.ndarray]) -> list[dict]:
    """``cluster_harmonics.csv``: one row per harmonic line of every CMG and place (a response point: the
    amplitudes of its acceleration (m/s^2) and rotation (rad); a CMG mount: the load amplitudes (N, N m))."""
    from analysis.metrics import QUANTITIES
    from common.quantities import LOAD_LABELS

    rows = []
    for k in range(d["harmonics/h"].size):
        head = {"source": str(d["harmonics/source"][k]), "h": float(d["harmonics/h"][k]),
                "frequency_hz": float(d["harmonics/frequency_hz"][k]), "speed_rpm": float(d["harmonics/speed_rpm"][k]),
                "tones": str(d["harmonics/label"][k]), "computed": bool(d["harmonics/valid"][k])}
        for p, name in enumerate(d["response_point/name"]):
            amp = d["harmonics/point_amplitude"][k, p]
            rows.append({**head, "at": f"point {name}", **{f"{q} [{u}]": float(a) for q, u, a in
                         zip(QUANTITIES, ("m/s^2",) * 3 + ("rad",) * 3, amp)}})
        for j, name in enumerate(d["cmg/name"]):
            amp = np.abs(d["harmonics/mount_load"][k, j])
            rows.append({**head, "at": f"mount of {name}", **{f"{q} [{u}]": float(a) for q, u, a in
                         zip(LOAD_LABELS, ("N",) * 3 + ("N m",) * 3, amp)}})
    cols = list(dict.fromkeys(c for r in rows for c in r))
    return [{c: r.get(c, "") for c in cols} for r in rows]


def harmonic_summary(d: dict[str, np.ndarray]) -> str:
    """Each harmonic line of every CMG: the largest response-point acceleration (mg) and rotation (micro-rad) over
    the points, the largest mount force (N) and moment (N m) over the mounts; lines not computed are listed."""
    out = [f"{'source':<10s} {'h':>7s} {'f [Hz]':>8s} {'max |a| [mg]':>13s} {'max |theta| [urad]':>19s} "
           f"{'max |F| [N]':>12s} {'max |M| [N m]':>14s}  tones"]
    for k in range(d["harmonics/h"].size):
        head = f"{d['harmonics/source'][k]!s:<10s} {d['harmonics/h'][k]:7.4g} {d['harmonics/frequency_hz'][k]:8.4g}"
        if not d["harmonics/valid"][k]:
            out.append(f"{head}  beyond the plate model's frequency range: not computed  {d['harmonics/label'][k]}")
            continue
        a, ld = d["harmonics/point_amplitude"][k], np.abs(d["harmonics/mount_load"][k])
        out.append(f"{head} {a[:, :3].max() / 9.80665e-3:13.4g} {a[:, 3:].max() * 1e6:19.4g} {ld[:, :3].max():12.4g} "
                   f"{ld[:, 3:].max():14.4g}  {d['harmonics/label'][k]}")
    return "\n".join(out)


def parse_sweep(text: str) -> np.ndarray:
    """The ``--sweep`` speeds (`pipelines.couple.parse_sweep`)."""
    from .couple import parse_sweep as parse

    return parse(text)


def run_cluster(args) -> int:
    """CLI entry (``args`` from ``pipelines.couple.parse_args``): the inputs are read and checked (cluster file,
    plate file, memory of every step including the envelope grid) before the output folder is prepared and
    locked, the figure workers start after that, and every file is published as one output set."""
    t_start = time.perf_counter()
    figures = None
    try:
        with OutputSet(args.out, "couple") as oset:
            try:
                resources.set_budget(resources.parse_bytes(args.max_memory) if args.max_memory else None)
                cluster, model, plate_path = cluster_model(args)
                from . import pointing as pointing_budget  # [[payload]] / [[requirement]] of the cluster file
                payloads = pointing_budget.from_cluster_text(cluster.source_toml, list(model.structure.point_names))
                rpm = parse_sweep(args.sweep)
                angles = parse_angles(args.angles if args.angles is not None else "0")
                est = jitter.estimate(model, cluster.envelope_angles, plate_path.stat().st_size, len(rpm), len(angles))
                knobs = {k: "use fewer envelope_angles in the cluster file" for k in est.steps}
                knobs["speed sweep"] = "use fewer sweep speeds (--sweep start:stop:step with a larger step)"
                knobs["transfer functions"] = ("use fewer --angles or a plate file with fewer frequencies "
                                               "(frequency.step_hz)")
                knobs["speed sweep"] += " or fewer --angles"
                knobs["coupled modes"] = "use fewer --angles"
                resources.check(est, knobs)
                oset.prepare(est.output_bytes)
                if not args.no_plots:
                    figures = FigureWriter()  # after the inputs are checked: a bad input costs no start-up
                d, timings = analyse(cluster, model.structure, transfers=True, sweep_rpm=rpm, angles_deg=angles,
                                     modes=True)
                fault_point("computed")
                st = model.structure
                attrs = {"cluster_toml": cluster.source_toml, "cluster_file": str(Path(args.cluster).resolve()),
                         **st.attrs, "command_line": args.command_line}  # as typed (pipelines.couple.parse_args)
                t0 = time.perf_counter()
                table = report.jitter_table(d)
                if figures is not None:
                    for func, fargs in report.figure_jobs(oset, d, plate_path):
                        figures.submit(func, *fargs)
                write_results(oset / "results.h5", CoupleResults(d, attrs), args.compress)
                report.write_csv(oset / "cluster_jitter.csv", table)
                report.write_csv(oset / "cluster_harmonics.csv", harmonic_rows(d))
                budget = None if payloads is None else pointing_budget.compute(d, *payloads, plate_path)
                if budget is not None:
                    pointing_budget.write(oset, budget, figures is not None)
                if figures is not None:
                    figures.wait()
                written = oset.publish()
                timings["write"] = time.perf_counter() - t0
            finally:
                if figures is not None:
                    figures.close()  # before the set is published or cleaned up
    except (ClusterError, PlateFileError, ValueError, KeyError, TypeError, FileNotFoundError, ImportError) as exc:
        return exit_bad_input(exc)
    timings["total"] = time.perf_counter() - t_start
    print(report.format_table(table, "Pointing jitter and acceleration at the response points (1x lines)"))
    n_conf = d["envelope/configurations"].shape[0]
    print(f"\n{len(cluster.cmgs)} CMGs, {len(d['lines/frequency_hz'])} line(s) "
          f"({', '.join(f'{f:g} Hz' for f in d['lines/frequency_hz'])}); envelope over {n_conf:,} gimbal configurations "
          f"({cluster.envelope_angles} angles per CMG); power into the plate "
          + ", ".join(f"{p:.3e} W" for p in d["total/power_into_plate"]))
    print("max |theta| over the gimbal configurations (given phases): " + ", ".join(
        f"{p} {v * 1e6:.3g} urad" for p, v in zip(d["response_point/name"], report.theta_envelope_max(d))))
    print("\nHarmonic lines of every CMG at the operating configuration (cluster_harmonics.csv)\n" + harmonic_summary(d))
    if budget is not None:
        print("\n" + pointing_budget.summary(budget))
    print(est.summary() + f"; measured peak {resources.fmt_bytes(resources.peak_rss_bytes())}")
    print("wall time [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in timings.items()))
    print("written: " + ", ".join(str(w) for w in written))
    return 0

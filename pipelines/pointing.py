"""python -m pipelines.pointing RESULTS.h5 [--payloads FILE.toml] [--requirements FILE.toml] --out DIR

The pointing budget of a cluster run (or of a single couple run with response points, at its gimbal angle 0):
each payload's line of sight from the response-point motion
of every harmonic line of every CMG (``harmonics/point_disp`` of ``results.h5``: the lines of each CMG's
``disturbance`` file, else its imbalance at 1x; one phasor per line), the
ECSS indices at the requirements' windows, values at their confidence levels and statistical
interpretations, margins and verdicts, the contributors ranked (docs/pointing.md).

Outputs (one output set ``pointing``): ``pointing_budget.csv``, ``pointing_contributors.csv``,
``pointing_tones.csv`` (every payload's LOS phasors), ``pointing_lines.csv`` (each line's LOS amplitude:
given phases, worst case, quantiles over random relative phases), ``pointing_contributors.png``,
``pointing_cumulative_rms.png``; ``pointing_modes.csv`` (each plate mode's share of every requirement's
index, when the plate file is at hand), with ``--time-check SEEDS`` also ``pointing_time_check.csv``.
Payloads and requirements may sit in one TOML file.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from common.cli import exit_bad_input
from common.files import read_toml
from common.outputs import OutputSet, check_member, guarded_main
from fem.plate_file import read_plate
from pipelines import pointing_modes
from pipelines.results_file import read_results
from pointing import budget, report
from pointing.payload import Payload, PayloadError, parse_payloads
from pointing.spectra import Tones

URAD = 1e6


def payload_tones(d: dict, payload: Payload) -> Tones:
    """LOS phasors of ``payload`` [K]: the response-point motion (given phases) through S of every harmonic line of
    every CMG inside the plate model's range (``harmonics/...``: the CMG's ``disturbance`` file, else its
    imbalance at 1x), or of each CMG at its 1x line (``operating/point_disp``) for results without harmonic lines."""
    names = list(d["response_point/name"])
    idx = [names.index(p) for p in payload.points]
    if "harmonics/point_disp" in d:
        ok = np.asarray(d["harmonics/valid"], dtype=bool)
        disp, f = d["harmonics/point_disp"][ok], d["harmonics/frequency_hz"][ok]
        src, h = d["harmonics/source"][ok], d["harmonics/h"][ok]
    else:
        disp, f = d["operating/point_disp"], d["lines/frequency_hz"][d["cmg/line"]]
        src, h = d["cmg/name"], np.ones(f.size)
    q = disp[:, idx, :].reshape(disp.shape[0], -1)  # [K, 6P]
    return Tones(f, q @ payload.S.T, [str(s) for s in src], h)


def operating_view(d: dict, path) -> dict:
    """The datasets of a results file with its operating point (``operating/*``): a cluster run's own, or those of
    a single-CMG run's gimbal angle 0 (its operating angle) from the fundamentals over the grid."""
    if "operating/point_disp" in d:
        return d
    if "flexible/point_disp_fundamental" not in d:
        raise ValueError(f"'{path}' has no response-point results (operating/point_disp or "
                         "flexible/point_disp_fundamental): its plate file has no response points")
    k = np.flatnonzero(np.isclose(np.asarray(d["gimbal_angle_deg"], dtype=float) % 360.0, 0.0))
    if not k.size:
        raise ValueError(f"'{path}': gimbal angle 0 (the operating configuration) is not among its --angles; rerun "
                         "python -m pipelines.couple with --angles including 0")
    k = int(k[0])
    return {**d, "operating/point_disp": np.moveaxis(d["flexible/point_disp_fundamental"][k], -1, 0),
            "operating/mount_load": np.moveaxis(d["flexible/reaction_load_fundamental"][k], -1, 0)}


def tone_view(d: dict) -> dict:
    """``d`` seen by the plate-mode attribution (`pipelines.pointing_modes`) with one entry per budget tone: the
    computed harmonic lines in place of the 1x operating point (each line its own "source" and "line")."""
    if "harmonics/point_disp" not in d:
        return d
    ok = np.asarray(d["harmonics/valid"], dtype=bool)
    return {**d, "operating/mount_load": d["harmonics/mount_load"][ok],
            "operating/point_disp": d["harmonics/point_disp"][ok],
            "lines/frequency_hz": d["harmonics/frequency_hz"][ok], "cmg/line": np.arange(int(ok.sum()))}


def tone_rows(name: str, tones: Tones, los_names: list[str]) -> list[dict]:
    """One row per phasor and LOS component: amplitude (micro-rad), phase (deg), mean square."""
    rows = []
    for i in range(tones.frequency_hz.size):
        for k, ax in enumerate(los_names):
            a = tones.amplitude[i, k]
            rows.append({"payload": name, "source": tones.source[i], "harmonic": float(tones.harmonic[i]),
                         "frequency_hz": float(tones.frequency_hz[i]), "axis": ax,
                         "amplitude_urad": float(abs(a)) * URAD, "phase_deg": float(np.degrees(np.angle(a))),
                         "mean_square_urad2": 0.5 * float(abs(a)) ** 2 * URAD**2})
    return rows


def parse_inputs(payload_doc: dict, requirement_doc: dict, point_names: list[str], where: str
                 ) -> tuple[list[Payload], list[budget.Requirement]]:
    """``[[payload]]`` and ``[[requirement]]`` tables (``where`` names their file in the messages)."""
    if "payload" not in payload_doc:
        raise ValueError(f"{where}: no [[payload]] tables")
    payloads = parse_payloads(payload_doc.get("payload"), point_names)
    if "requirement" not in requirement_doc:
        raise ValueError(f"{where}: no [[requirement]] tables (give them there or with --requirements)")
    return payloads, budget.parse_requirements(requirement_doc.get("requirement"),
                                               {p.name: p.los_names for p in payloads})


@dataclass
class Budget:
    """Every table of a pointing budget (lists of rows) and the notes to print."""

    payloads: list[Payload]
    tones: dict[str, Tones]
    rows: list[dict]
    contributors: dict[str, list[dict]]
    tables: dict[str, list[dict]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    specs: dict[str, list] = field(default_factory=dict)  # payload -> the IndexSpecs of its requirements


def compute(d: dict, payloads: list[Payload], reqs: list[budget.Requirement], plate_path: Path | None = None,
            samples: int = budget.MC_SAMPLES, seed: int = 0, time_check: int = 0) -> Budget:
    """The budget of cluster results ``d`` (datasets of ``results.h5``)."""
    by_name = {p.name: p for p in payloads}
    tones = {p.name: payload_tones(d, p) for p in payloads}
    rows, contrib, contrib_rows = [], {}, []
    for r in reqs:
        p = by_name[r.payload]
        rows.append(budget.evaluate(r, tones[r.payload], p.los_names, n=samples, seed=seed))
        c = budget.contributors(r, tones[r.payload], p.los_names)
        contrib[f"{r.payload}: {r.label}"] = c
        contrib_rows += c
    out = Budget(payloads, tones, rows, contrib)
    if "harmonics/valid" in d and not np.all(d["harmonics/valid"]):
        left = [f"{s} h = {h:g} ({f:g} Hz)" for s, h, f, ok in zip(d["harmonics/source"], d["harmonics/h"],
                                                                  d["harmonics/frequency_hz"], d["harmonics/valid"])
                if not ok]
        out.notes.append("harmonic lines beyond the plate model's frequency range left out of the budget: "
                         + ", ".join(left))
    out.tables["pointing_budget.csv"] = rows
    out.tables["pointing_contributors.csv"] = contrib_rows
    out.tables["pointing_tones.csv"] = [row for p in payloads for row in tone_rows(p.name, tones[p.name], p.los_names)]
    out.tables["pointing_lines.csv"] = [row for p in payloads for row in
                                        budget.line_table(p.name, tones[p.name], p.los_names, n=samples, seed=seed)]
    if plate_path is None or not Path(plate_path).is_file():
        out.notes.append(f"plate-mode attribution skipped: no plate file ({plate_path or 'not named by the results'})")
    else:
        try:
            dt = tone_view(d)
            natural, parts = pointing_modes.modal_parts(dt, read_plate(plate_path))
            out.tables["pointing_modes.csv"] = [row for r in reqs for row in
                                                pointing_modes.mode_rows(r, by_name[r.payload], dt, natural, parts)]
        except (pointing_modes.ModalMismatch, OSError, ValueError, KeyError) as exc:
            out.notes.append(f"plate-mode attribution skipped: {plate_path}: {exc}")
    if time_check:
        check = [row for r in reqs for row in
                 budget.time_check(r, tones[r.payload], by_name[r.payload].los_names, time_check, samples)]
        out.tables["pointing_time_check.csv"] = check
        rms = max(abs(r["rms_rel_error"]) for r in check)
        vals = [abs(r["value_rel_error"]) for r in check if r["value_rel_error"] != ""]
        out.notes.append(f"time-domain check, {time_check} seeds per requirement: RMS within {100 * rms:.3f} % of the "
                         "frequency domain" + (f", values at the confidence level within {100 * max(vals):.2f} %"
                                               if vals else ""))
    for r in reqs:
        out.specs.setdefault(r.payload, []).append(r.spec)
    return out


def write(oset: OutputSet, b: Budget, plots: bool = True) -> None:
    """Write the budget's files into a prepared output set."""
    for name, rows in b.tables.items():
        report.write_csv(oset / name, rows)
    if plots:
        report.plot_contributors(oset / "pointing_contributors.png", b.contributors)
        report.plot_cumulative_rms(oset / "pointing_cumulative_rms.png", b.tones, b.specs)


def summary(b: Budget) -> str:
    """The payloads, the budget table and the notes, as printed by the commands."""
    lines = [f"{p.name}: {p.describe()}" for p in b.payloads]
    lines += ["", "Pointing budget (micro-rad; value at the confidence level, margin = 1 - value / limit)",
              report.format_budget(b.rows)] + b.notes
    return "\n".join(lines)


def from_cluster_text(text: str, point_names: list[str]) -> tuple[list[Payload], list[budget.Requirement]] | None:
    """The ``[[payload]]`` and ``[[requirement]]`` tables of a cluster file's text, checked against the plate's
    response points; None when the file has no payloads (ValueError subclasses name the field)."""
    doc = tomllib.loads(text)
    if "payload" not in doc and "requirement" not in doc:
        return None
    return parse_inputs(doc, doc, point_names, "--cluster")


def publish(folder: Path, b: Budget, plots: bool = True) -> list[Path]:
    """Write the budget as the output set ``pointing`` in ``folder``; the published paths."""
    with OutputSet(folder, "pointing") as oset:
        oset.prepare()
        write(oset, b, plots)
        return oset.publish()


def parse_args(argv):
    p = argparse.ArgumentParser(prog="python -m pipelines.pointing", description=__doc__.split("\n\n")[0])
    p.add_argument("results", type=Path, help="results.h5 of a cluster run (python -m pipelines.couple --cluster)")
    p.add_argument("--payloads", type=Path, help="TOML with [[payload]] tables (default: the cluster file's, as "
                   "stored in the results file)")
    p.add_argument("--requirements", type=Path, help="TOML with [[requirement]] tables (default: the payloads file)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--samples", type=int, default=budget.MC_SAMPLES, help="Monte Carlo samples (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default %(default)s)")
    p.add_argument("--plate", type=Path, help="plate file for the attribution to plate modes (default: the one the "
                   "results file names; skipped with a note when it is missing or does not reproduce the results)")
    p.add_argument("--time-check", type=int, default=0, metavar="SEEDS",
                   help="also synthesize SEEDS random-phase LOS records per requirement and compare the windowed "
                        "statistics computed from the samples with the frequency-domain values "
                        "(pointing_time_check.csv)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="do not print the budget table")
    return p.parse_args(argv)


@guarded_main
def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        if args.samples < 100:
            raise ValueError(f"--samples {args.samples}: expected at least 100")
        if not 0 <= args.time_check <= 1000:
            raise ValueError(f"--time-check {args.time_check}: expected 0 to 1000 seeds")
        if not args.results.is_file():
            raise FileNotFoundError(f"results file '{args.results}' not found")
        check_member(args.results)
        res = read_results(args.results)
        d = operating_view(res.datasets, args.results)
        if args.payloads is not None:
            doc, where = read_toml(args.payloads, "payloads file", ValueError)[0], str(args.payloads)
        else:
            doc, where = tomllib.loads(res.attrs.get("cluster_toml", "")), f"the cluster file of '{args.results}'"
            if "payload" not in doc:
                raise ValueError(f"{where} has no [[payload]] tables: give --payloads FILE.toml")
        req_doc = doc if args.requirements is None else read_toml(args.requirements, "requirements file", ValueError)[0]
        payloads, reqs = parse_inputs(doc, req_doc, [str(s) for s in d["response_point/name"]],
                                      where if args.requirements is None else str(args.requirements))
    except (PayloadError, budget.RequirementError, ValueError, KeyError, FileNotFoundError, OSError,
            tomllib.TOMLDecodeError) as exc:
        return exit_bad_input(exc)
    plate_path = args.plate or (Path(res.attrs["plate_file"]) if res.attrs.get("plate_file") else None)
    b = compute(d, payloads, reqs, plate_path, args.samples, args.seed, args.time_check)
    written = publish(args.out, b, not args.no_plots)
    if not args.quiet:
        print(summary(b))
        print("written: " + ", ".join(str(w) for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Build the plate substructure: ``python -m pipelines.build_plate``.

Writes the plate HDF5 file (default ``out/plate.h5``), the mode shapes for
ParaView (``out/plate_modes.vtu``) and a summary figure
(``out/plate_summary.png``), and prints a summary table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.sparse.linalg import ArpackError, ArpackNoConvergence
from tqdm import tqdm

from common import resources
from common.background import ForkedCall
from common.cli import exit_bad_input, print_error
from common.plotting import FigureWriter
from common.outputs import OutputError, OutputSet, fault_point, guarded_main
from fem.build import build
from fem.config import ConfigError, PlateConfig
from fem.estimate import LONG_RUN_S, check_mode_search, plate_file_write
from fem.estimate import plate_build as plate_estimate
from fem.export import summary_data, write_modes_vtu, write_summary_png
from fem.mesh import boundary_lengths, outline_length
from fem.modal import eigensolver_for
from fem.plate_file import write_plate

DEFAULT_OUT = Path("out/plate.h5")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m pipelines.build_plate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, help="TOML file with the keys to change (see fem/default_plate.toml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one key, e.g. --set mesh.edge_size=0.003 --set mounts.0.size=0.12 (repeatable)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"plate HDF5 file to write (default {DEFAULT_OUT})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--max-memory", metavar="SIZE", help="refuse to start if the estimated peak memory exceeds SIZE "
                   "(e.g. 4G; default: the memory available)")
    p.add_argument("--keys", action="store_true", help="list every configuration key with its unit, form and meaning, then exit")
    return p.parse_args(argv)


def mesh_lines(model) -> list[str]:
    """Mesh intake (cells by type) and every boundary part with its length and condition."""
    lines = [f"mesh input        {model.mesh.intake.describe()}"] if getattr(model.mesh, "intake", None) else []
    parts = ", ".join(f"{name} {length:.4f} m {model.edges.get(name, '?')}"
                      for name, length in boundary_lengths(model.mesh).items())
    return lines + [f"outline           {outline_length(model.mesh):.4f} m: {parts}"]


def summary_table(result, out: Path, wall: dict[str, float], cpu: dict[str, float] | None = None) -> str:
    """Human-readable summary of a build; ``wall`` and ``cpu`` [s] per step (CPU: user + system of this
    process, its threads included; ``static``: the forked child's)."""
    m = result.model
    modes = result.modes
    letter = {"rigid": "R", "bending": "B", "in-plane": "P"}
    counts = {k: result.mode_kind.count(k) for k in ("rigid", "bending", "in-plane")}
    support = (f"free: {result.n_rigid} rigid-body mode{'s' if result.n_rigid != 1 else ''}" if result.free
               else "supported (no rigid-body mode)")
    lines = [
        f"plate file        {out}",
        f"mesh              {m.mesh.t.shape[1]} Q9 elements, {m.n_nodes} nodes, {m.Kr.shape[0]} DOFs after constraints",
        *mesh_lines(m),
        f"laminate          h = {m.laminate.thickness * 1e3:.2f} mm, shear model {m.laminate.resolved_shear_model}",
        f"mass              {m.total_mass():.4f} kg  (area {m.area():.4f} m^2)",
        f"boundary          {support}",
        f"modes             {len(modes)} (rule: {result.config.cutoff_hz():g} Hz cut-off, at least "
        f"{result.config.modes.min_modes} flexible); damping {result.damping.model} = {result.damping.value:g}",
        f"mode types        {counts['rigid']} rigid (R), {counts['bending']} bending (B), "
        f"{counts['in-plane']} in-plane (P; in-plane strain energy > 50 %)",
        "first frequencies " + ", ".join(f"{f:.2f} {letter[k]}" for f, k in
                                         list(zip(modes.frequency_hz, result.mode_kind))[result.n_rigid:][:8]) + " Hz",
    ]
    inplane = [f for f, k in zip(modes.frequency_hz, result.mode_kind) if k == "in-plane"]
    if inplane:
        lines.append("in-plane modes    " + ", ".join(f"{f:.2f}" for f in inplane[:8]) + " Hz")
    if not result.has_mounts:
        lines.append("mounts            none: modes only (no FRF; couple needs a plate with a mount)")
    else:
        lines.append(f"FRF grid          {result.frequency_hz[0]:g}-{result.frequency_hz[-1]:g} Hz, "
                     f"{len(result.frequency_hz)} points")
        if result.static_receptance is not None:
            lines.append("static mount stiffness (diagonal of K_bb = inverse static receptance):")
            K = np.linalg.inv(result.static_receptance)
            for i, lab in enumerate(result.labels):
                unit = "N/m" if "+U" in lab else "N m/rad"
                lines.append(f"  {lab:<14s} {K[i, i]:12.4e} {unit}")
        else:
            r = result.n_rigid
            phi = result.mount_shapes[:, :r]  # [6M, r]
            mass = np.linalg.pinv(phi[:6] @ phi[:6].T) if r >= 6 else None
            if mass is not None:
                lines.append(f"rigid-body mass at {result.labels[0].split('+')[0]} (inverse of the rigid-body mass line): "
                             f"m = {mass[0, 0]:.4f} kg, inertia diag {np.diag(mass)[3:].round(6).tolist()} kg m^2")
            lines.append("elastic (inertia-relief) mount flexibility, diagonal:")
            for i, lab in enumerate(result.labels):
                unit = "m/N" if "+U" in lab else "rad/(N m)"
                lines.append(f"  {lab:<14s} {result.elastic_flexibility[i, i]:12.4e} {unit}")
    for note in result.notes:
        lines.append(note if note.startswith("warning:") else f"note: {note}")
    lines.append("wall time [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in wall.items()))
    if cpu:
        lines.append("cpu time [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in cpu.items()))
    return "\n".join(lines)


def keys_table() -> str:
    """Every configuration key: dotted key, unit, expected form, meaning."""
    rows = [f"{k:<28s} {u or '-':<7s} {form}: {doc}" for k, (u, form, doc) in PlateConfig.describe_keys().items()]
    return "\n".join(rows)


def output_set(out: Path) -> OutputSet:
    """The plate file and its companions, published together into ``out``'s folder (set name: the file's stem)."""
    if out.is_dir():
        raise OutputError(f"--out '{out}' is a folder; expected the plate file to write, e.g. {out / 'plate.h5'}")
    return OutputSet(out.parent, out.stem, command="build_plate")


def output_names(out: Path, cfg: PlateConfig) -> list[str]:
    """The file names a build writes next to ``out`` (checked before the build: none may belong to another set)."""
    return [out.name] + ([f"{out.stem}_modes.vtu"] if cfg.output.vtu else []) + (
        [f"{out.stem}_summary.png"] if cfg.output.png else [])


@guarded_main
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.keys:
        print(keys_table())
        return 0
    t_start, c_start = time.perf_counter(), time.process_time()
    try:
        resources.set_budget(resources.parse_bytes(args.max_memory) if args.max_memory else None)
        cfg = PlateConfig.load(args.config, args.overrides)
        est, n_dof = plate_estimate(cfg)
        eigensolver_for(n_dof)  # a bad CMGPLATE_EIGENSOLVER is refused before any work
        est.add("write plate file", plate_file_write(cfg, n_dof), 0.0)
        resources.check(est, {
            "mesh": f"coarsen the mesh (mesh.element_size, mesh.edge_size: about {n_dof} DOFs)",
            "model, modes, static solves": f"coarsen the mesh (mesh.element_size, mesh.edge_size, mesh.growth: "
                                           f"about {n_dof} DOFs)",
            "FRF": f"use fewer frequencies (frequency.step_hz) or coarsen the mesh (about {n_dof} DOFs)",
            "write plate file": f"use fewer frequencies (frequency.step_hz) or modes, or coarsen the mesh "
                                f"(about {n_dof} DOFs)"})
        if est.seconds > LONG_RUN_S:  # said before a long build starts (a huge mode search ran minutes in silence)
            print(f"note: estimated compute time {est.seconds:.0f} s ({n_dof} DOFs, "
                  f"{check_mode_search(cfg)} modes)", file=sys.stderr)
        with output_set(args.out) as oset:
            oset.prepare(files=output_names(args.out, cfg))
            steps = ["build model, modes, FRF", "write plate file"]
            if cfg.output.vtu:
                steps.append("write VTU")
            if cfg.output.png:
                steps.append("write PNG")
            # the summary PNG is drawn by a worker process that imports matplotlib during the build
            figures = FigureWriter(workers=2) if cfg.output.png else None
            try:
                bar = tqdm(total=len(steps), desc="build_plate", disable=args.quiet, unit="step")
                bar.set_postfix_str(steps[0])
                result = build(cfg)
                for note in result.notes:
                    if note.startswith("warning:"):
                        tqdm.write(note, file=sys.stderr)  # above the bar, not on its line
                bar.update()
                fault_point("computed")
                wall, cpu = dict(result.timings), dict(result.cpu_timings)
                out = args.out
                # the VTU is written by a forked child (it inherits the result: nothing pickled) beside the plate file
                vtu = ForkedCall(write_modes_vtu, oset.path(f"{out.stem}_modes.vtu"), result) if cfg.output.vtu else None
                if figures is not None:  # the slowest writer, in the worker started before the build
                    figures.submit(write_summary_png, oset.path(f"{out.stem}_summary.png"), summary_data(result))
                t0, c0 = time.perf_counter(), time.process_time()
                bar.set_postfix_str(steps[1])
                try:
                    write_plate(oset.path(out.name), result)
                    wall["write_h5"], cpu["write_h5"] = time.perf_counter() - t0, time.process_time() - c0
                    bar.update()
                    if vtu is not None:
                        t0 = time.perf_counter()
                        bar.set_postfix_str("write VTU")
                        vtu.result()
                        wall["write_vtu_wait"] = time.perf_counter() - t0  # beside the plate file
                        bar.update()
                except BaseException:
                    if vtu is not None:
                        vtu.cancel()  # stops the child: no VTU is written after an error
                    raise
                if figures is not None:
                    t0 = time.perf_counter()
                    bar.set_postfix_str("write PNG")
                    figures.wait()
                    wall["write_png_wait"] = time.perf_counter() - t0  # beside the writers above
                    bar.update()
            finally:
                if figures is not None:
                    figures.close()  # after an error: stops the worker
            bar.close()
            oset.publish()
    except (ArpackError, ArpackNoConvergence) as exc:
        print_error(f"the eigen solution (ARPACK) failed: {exc}; the stiffness and mass of the configuration are "
                    "not a usable plate (check laminate densities and moduli: laminate.preset / laminate.layers, "
                    "and boundary.*), nothing was written")
        return 2
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        return exit_bad_input(exc)
    wall["total"] = time.perf_counter() - t_start
    cpu["total"] = time.process_time() - c_start
    print(summary_table(result, out, wall, cpu))
    print(est.summary() + f"; measured peak {resources.fmt_bytes(resources.peak_rss_bytes())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

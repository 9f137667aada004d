"""``python -m pipelines.couple --disturbance FILE.toml``: the disturbance run inside the couple step.

The harmonic lines of the model over the couple's ``--sweep`` speeds up to the
operating speed (``speed_rpm``: the run-up), at the couple's gimbal angles, on
its plate; the files of `pipelines.disturbance_outputs` (``disturbance.h5``,
``critical_speeds.csv``, ``design_loads.csv``, ``design_loads_by_angle.csv`` beside
``table5.csv``, ``installed_ratio_by_line.csv``, the waterfall) go into the couple's
output set, and the summary is printed after Table 5.
"""

from __future__ import annotations

from pathlib import Path

HELP = ("wheel disturbance model (docs/disturbance.md): its harmonic lines over the --sweep speeds up to speed_rpm, "
        "critical speeds, design loads and the waterfall, written beside Table 5")


def check_disturbance(args):
    """The model of ``args.disturbance`` (read before any computation: a bad file stops the job first)."""
    from disturbance import read_model

    moved = [opt for opt, key, default in (("--mount", "mount", None), ("--gimbal-azimuth", "gimbal_azimuth", 90.0),
                                           ("--wedge-tilt", "wedge_tilt", 0.0))
             if getattr(args, key, default) != default]
    if moved:
        raise ValueError(f"--disturbance: {', '.join(moved)} not supported with a disturbance model yet (the harmonic "
                         "lines use the default mounting: the plate's first mount, gimbal axis along plate y)")
    return read_model(args.disturbance)


def couple_disturbance(args, oset, model=None) -> tuple[list[Path], str]:
    """Run the disturbance analysis of a couple command line ``args`` into ``oset``; (paths, summary text)."""
    from disturbance import model_to_toml

    from common.cli import parse_angles

    from . import disturbance_report as rep
    from .couple import DEFAULT_ANGLES, load_params, parse_sweep, plot_index
    from .disturbance import _plate
    from .disturbance_analysis import run_disturbance
    from .disturbance_outputs import disturbance_summary, write_disturbance_outputs

    model = model or check_disturbance(args)
    params = load_params(args)
    theta_deg = parse_angles(args.angles if args.angles is not None else DEFAULT_ANGLES)
    k = plot_index(theta_deg, args.plot_angle)
    rpm = parse_sweep(args.sweep)
    rpm = rpm[rpm <= params.speed_rpm * (1 + 1e-12)]
    if rpm.size == 0:
        raise ValueError(f"--disturbance: no --sweep speed between 0 and speed_rpm = {params.speed_rpm:g} rpm")
    plate = _plate(args)
    f_min = 0.0 if plate.fe is not None else float(plate.frequency_hz[0])
    run = run_disturbance(params, model, theta_deg, rpm, lambda f: plate.receptance(f, [0]),
                          float(plate.frequency_hz[-1]), plate.fe, grid_hz=plate.frequency_hz, f_min_hz=f_min)
    units = rep.parse_units([])
    attrs = {"disturbance_model_toml": model_to_toml(model), "cmg_parameters_toml": params.to_toml_str(),
             "command_line": args.command_line, **plate.attrs}
    written = write_disturbance_outputs(oset, run, units, attrs, k, plots=not args.no_plots)
    text = "\n".join(run.notes + [disturbance_summary(run, units, k, params.speed_rpm)])
    return written, text

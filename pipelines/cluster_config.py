"""The cluster file: several CMGs on one panel (documented in docs/cluster.md).

```toml
plate = "../../out/pyramid4_plate.h5"   # plate file (relative to this file); --plate overrides
envelope_angles = 12                    # gimbal-angle grid per CMG for the envelope (0, 30, ... deg)

[[cmg]]
name = "cmg1"
mount = "m1"                 # a mount of the plate file
parameters = ""              # CMG parameter TOML (keys of cmg/defaults.toml), relative to this file; "" = defaults
overrides = {}               # parameter overrides, e.g. {"imbalance.static" = 2e-5}
gimbal_azimuth_deg = 0.0     # azimuth of the gimbal axis in the plate plane, from plate x (90 = plate y)
wedge_tilt_deg = 35.26       # elevation of the gimbal axis above the panel (90 - pyramid skew angle)
gimbal_angle_deg = 0.0       # operating gimbal angle
speed_rpm = 6000.0           # wheel speed (required)
phase_deg = 0.0              # phase of this wheel's imbalance (required)
isolator = ""                # isolator file between this CMG and its mount (docs/isolators.md); "" = bolted
disturbance = ""             # wheel disturbance file (docs/disturbance.md); "" = the imbalance of the parameters
```

Orientation: frame 0 of a CMG in plate axes is ``R_0 = R_z(azimuth - 90 deg) R_x(tilt)``
(columns = frame-0 axes in plate components), so its gimbal axis ``y0`` is
``(cos a cos t, sin a cos t, sin t)``; azimuth 90, tilt 0 give ``R_0 = I`` (the
single-CMG default). The pyramid: ``a_i = 0, 90, 180, 270`` and ``t = 90 - 54.74``
deg give ``g_i = (sin b cos a_i, sin b sin a_i, cos b)``.
The wheel speed ``speed_rpm`` and ``overrides`` replace the parameter file's values;
``phase_deg`` is added to both imbalance phases of the parameter file, and to the phase of every tone of
the ``disturbance`` file (whose harmonic lines the run reports at the operating configuration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cmg
from analysis.sources import CMGSource, mounting_rotation
from common.files import read_toml

CMG_KEYS = {"name": None, "mount": None, "parameters": "", "overrides": {}, "gimbal_azimuth_deg": 90.0,
            "wedge_tilt_deg": 0.0, "gimbal_angle_deg": 0.0, "speed_rpm": None, "phase_deg": None, "isolator": "",
            "disturbance": ""}
TOP_KEYS = {"plate": "", "envelope_angles": 12, "cmg": None,
            "payload": None, "requirement": None}  # pointing budget tables, read by pipelines.pointing
REQUIRED = ("name", "mount", "speed_rpm", "phase_deg")


class ClusterError(ValueError):
    """Invalid cluster description; the message names the field and the expected form."""


@dataclass(frozen=True)
class Cluster:
    """A validated cluster: CMGs in file order, the plate file, the envelope grid size."""

    cmgs: tuple[CMGSource, ...]
    plate: Path | None
    envelope_angles: int
    source_toml: str
    isolators: tuple = ()
    """One `isolators.Isolator` (or None: bolted) per CMG, from each ``[[cmg]]``'s ``isolator`` file; empty when none."""
    disturbances: tuple = ()
    """One `disturbance.DisturbanceModel` (or None: the parameters' imbalance) per CMG, from each ``[[cmg]]``'s
    ``disturbance`` file, its tone phases shifted by ``phase_deg``; empty when none."""

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.cmgs]


ANGLE_LIMIT_DEG = 360.0
"""Angles of a cluster file (phase, azimuth, gimbal angle) lie within -360 .. 360 deg."""
SPEED_LIMIT_RPM = 1e6
"""Wheel speeds above this are refused as a unit mistake (the plate model's range is checked later)."""


def _number(v: Any, key: str, unit: str, lo: float | None = None, lo_open: bool = False,
            hi: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and v > hi):
        rule = "" if lo is None else f" {'>' if lo_open else '>='} {lo:g}"
        rule += "" if hi is None else f"{' and' if rule else ''} <= {hi:g}"
        raise ClusterError(f"{key} must be a number{rule} [{unit}], got {v!r}")
    return float(v)


def _angle(v: Any, key: str) -> float:
    """An angle in deg within +-`ANGLE_LIMIT_DEG`, in rad."""
    return math.radians(_number(v, key, "deg", -ANGLE_LIMIT_DEG, False, ANGLE_LIMIT_DEG))


def _file_key(item: dict, i: int, key: str, kind: str, base_dir: Path) -> Path | None:
    """The path given by ``[[cmg]]`` number i under ``key`` (relative to the cluster file), or None when absent."""
    name = item.get(key, "")
    if not isinstance(name, str):
        raise ClusterError(f"cmg.{i}.{key} must be the path of {kind} (string), got {name!r}")
    if not name:
        return None
    p = Path(name) if Path(name).is_absolute() else base_dir / name
    if not p.is_file():
        raise ClusterError(f"cmg.{i}.{key}: no such file '{p}' ({kind}; the path is relative to the cluster file)")
    return p


def _isolator(item: dict, i: int, base_dir: Path):
    """The ``isolator`` file of ``[[cmg]]`` number i (docs/isolators.md), or None."""
    p = _file_key(item, i, "isolator", "an isolator file, docs/isolators.md", base_dir)
    if p is None:
        return None
    from isolators import IsolatorError
    from isolators.file import load_isolator

    try:
        return load_isolator(p)
    except IsolatorError as exc:
        raise ClusterError(f"cmg.{i}.isolator: {exc}") from None


def _disturbance(item: dict, i: int, base_dir: Path, phase_rad: float):
    """The ``disturbance`` file of ``[[cmg]]`` number i (docs/disturbance.md), every tone phase + ``phase_rad``;
    or None."""
    p = _file_key(item, i, "disturbance", "a TOML wheel model, docs/disturbance.md", base_dir)
    if p is None:
        return None
    from disturbance import read_model

    try:
        model = read_model(p)
    except (ValueError, OSError) as exc:
        raise ClusterError(f"cmg.{i}.disturbance: {exc}") from None
    return replace(model, tables=tuple(replace(t, phase_rad=t.phase_rad + phase_rad) for t in model.tables))


def _cmg_entry(item: Any, i: int, base_dir: Path) -> CMGSource:
    where = f"cmg.{i}"
    if not isinstance(item, dict):
        raise ClusterError(f"{where} must be a table [[cmg]] with keys {sorted(CMG_KEYS)}")
    unknown = sorted(set(item) - set(CMG_KEYS))
    if unknown:
        raise ClusterError(f"unknown key '{where}.{unknown[0]}' (valid: {sorted(CMG_KEYS)})")
    missing = [k for k in REQUIRED if k not in item]
    if missing:
        hint = {"speed_rpm": "the wheel speed in rpm", "phase_deg": "the imbalance phase in deg",
                "name": "a name", "mount": "the plate mount it sits on"}
        raise ClusterError(f"{where}.{missing[0]} is missing: give {hint[missing[0]]}")
    v = {**CMG_KEYS, **item}
    for key in ("name", "mount", "parameters"):
        if not isinstance(v[key], str) or (key != "parameters" and (not v[key] or "+" in v[key] or "/" in v[key])):
            raise ClusterError(f"{where}.{key} must be a {'' if key == 'parameters' else 'non-empty '}string"
                               f"{'' if key == 'parameters' else ' without + or /'}, got {v[key]!r}")
    if not isinstance(v["overrides"], dict):
        raise ClusterError(f"{where}.overrides must be a table of CMG parameters, e.g. {{\"imbalance.static\" = 2e-5}}")
    speed = _number(v["speed_rpm"], f"{where}.speed_rpm", "rpm", 0.0, True, SPEED_LIMIT_RPM)
    phase = _angle(v["phase_deg"], f"{where}.phase_deg")
    az = _angle(v["gimbal_azimuth_deg"], f"{where}.gimbal_azimuth_deg")
    tilt_deg = _number(v["wedge_tilt_deg"], f"{where}.wedge_tilt_deg", "deg")
    if not -90.0 < tilt_deg < 90.0:
        raise ClusterError(f"{where}.wedge_tilt_deg must be in (-90, 90) deg, got {tilt_deg!r}")
    theta = _angle(v["gimbal_angle_deg"], f"{where}.gimbal_angle_deg")
    try:
        if v["parameters"]:
            p = Path(v["parameters"])
            p = p if p.is_absolute() else base_dir / p
            if not p.is_file():
                raise ClusterError(f"{where}.parameters: no such CMG parameter file '{p}'")
            params = cmg.CMGParams.from_toml(p)
        else:
            params = cmg.CMGParams.default()
        params = params.with_overrides(dict(v["overrides"]), source=f"{where}.overrides") if v["overrides"] else params
        im = params.imbalance
        params = params.with_overrides({"speed_rpm": speed,
                                        "imbalance.static_phase_rad": im.static_phase_rad + phase,
                                        "imbalance.dynamic_phase_rad": im.dynamic_phase_rad + phase},
                                       source=where)
    except ClusterError:
        raise
    except (KeyError, ValueError, TypeError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise ClusterError(f"{where}: {msg}") from exc
    return CMGSource(v["name"], v["mount"], params, mounting_rotation(az, math.radians(tilt_deg)), theta, phase)


def parse_cluster(data: dict, base_dir: Path, source_toml: str = "") -> Cluster:
    """A cluster from the parsed TOML ``data`` (relative paths against ``base_dir``)."""
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ClusterError(f"unknown key '{unknown[0]}' (valid: {sorted(TOP_KEYS)})")
    entries = data.get("cmg")
    if not isinstance(entries, list) or not entries:
        raise ClusterError("cmg must be a non-empty array of tables [[cmg]] (name, mount, speed_rpm, phase_deg, ...)")
    cmgs = tuple(_cmg_entry(item, i, base_dir) for i, item in enumerate(entries))
    isolators = tuple(_isolator(item, i, base_dir) for i, item in enumerate(entries))
    disturbances = tuple(_disturbance(item, i, base_dir, c.phase_rad) for i, (item, c) in enumerate(zip(entries, cmgs)))
    # a CMG with a wheel model: its 1x datasets (operating point, sums, envelope, sweeps) take the model's h = 1 line
    cmgs = tuple(c if d is None else replace(c, unit_load_1x=d.lines().unit_load_at(1.0)) for c, d in zip(cmgs, disturbances))
    names = [c.name for c in cmgs]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ClusterError(f"cmg.{i}.name '{n}' is used by two CMGs")
    n_env = data.get("envelope_angles", TOP_KEYS["envelope_angles"])
    if isinstance(n_env, bool) or not isinstance(n_env, int) or n_env < 1:
        raise ClusterError(f"envelope_angles must be a positive integer (gimbal angles per CMG), got {n_env!r}")
    plate = data.get("plate", "")
    if not isinstance(plate, str):
        raise ClusterError(f"plate must be the path of a plate file (string), got {plate!r}")
    plate_path = None if not plate else (Path(plate) if Path(plate).is_absolute() else base_dir / plate)
    return Cluster(cmgs, plate_path, n_env, source_toml, isolators if any(isolators) else (),
                   disturbances if any(d is not None for d in disturbances) else ())


def load_cluster(path: str | Path) -> Cluster:
    """Read and check a cluster TOML file."""
    path = Path(path)
    data, text = read_toml(path, "--cluster", ClusterError)
    return parse_cluster(data, path.resolve().parent, text)

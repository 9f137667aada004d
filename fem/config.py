"""Plate build configuration: TOML file + ``key=value`` overrides, validated.

The defaults are ``fem/default_plate.toml`` (documented there). A user file
only needs the keys it changes. Every key is checked: an unknown key, a
wrong type or an out-of-range value raises ``ConfigError`` naming the
dotted key (for example ``mounts.0.size``) and the expected form.
"""

from __future__ import annotations

import copy
import hashlib
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .constraints import EDGE_CONDITIONS
from .frf import DAMPING_MODELS, Damping
from .laminate import Laminate, Layer, ahsp
from .mounts import SHAPES, Footprint

LAYER_KEYS = {"name": "", "thickness": None, "E1": None, "E2": None, "nu12": None, "G12": None,
              "G13": None, "G23": None, "rho": None, "angle_deg": 0.0}
MOUNT_KEYS = {"name": None, "shape": "square", "size": None, "center": None}


class ConfigError(ValueError):
    """Invalid configuration; the message names the key and the expected form."""


def default_config() -> dict:
    """The embedded defaults as a nested dict."""
    text = resources.files("fem").joinpath("default_plate.toml").read_text()
    return tomllib.loads(text)


def parse_value(text: str) -> Any:
    """A TOML literal (number, bool, string, array, inline table), else the raw string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def set_dotted(cfg: dict, key: str, value: Any) -> None:
    """Set ``cfg[a][b][c] = value`` for ``key = "a.b.c"``; integers index lists (``mounts.0.size``)."""
    parts = key.split(".")
    node: Any = cfg
    path = []
    for part in parts[:-1]:
        path.append(part)
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ConfigError(f"--set {key}: '{'.'.join(path)}' must be a list index 0..{len(node) - 1}")
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node:
                raise ConfigError(f"--set {key}: unknown key '{'.'.join(path)}' (valid: {sorted(node)})")
            node = node[part]
        else:
            raise ConfigError(f"--set {key}: '{'.'.join(path[:-1])}' is not a table")
    last = parts[-1]
    if isinstance(node, list):
        if not last.isdigit() or int(last) >= len(node):
            raise ConfigError(f"--set {key}: '{last}' must be a list index 0..{len(node) - 1}")
        node[int(last)] = value
    elif isinstance(node, dict):
        if node and last not in node:
            raise ConfigError(f"--set {key}: unknown key '{key}' (valid: {sorted(node)})")
        node[last] = value
    else:
        raise ConfigError(f"--set {key}: cannot set a key inside a value")


def merge(base: dict, user: dict, where: str = "") -> dict:
    """Recursive merge of ``user`` over ``base``; unknown keys raise (free-form tables excepted)."""
    out = copy.deepcopy(base)
    for key, value in user.items():
        dotted = f"{where}{key}"
        if key not in base:
            raise ConfigError(f"unknown key '{dotted}' (valid keys here: {sorted(base)})")
        if isinstance(base[key], dict) and base[key] and isinstance(value, dict):
            out[key] = merge(base[key], value, dotted + ".")
        else:
            out[key] = copy.deepcopy(value)
    return out


def _num(cfg: dict, key: str, where: str, lo: float | None = None, lo_open: bool = False,
         hi: float | None = None) -> float:
    v = cfg.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise ConfigError(f"{where}{key} must be a number, got {v!r}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ConfigError(f"{where}{key} must be {'>' if lo_open else '>='} {lo:g}, got {v!r}")
    if hi is not None and v > hi:
        raise ConfigError(f"{where}{key} must be <= {hi:g}, got {v!r}")
    return float(v)


def _entry(item: Any, where: str, defaults: dict) -> dict:
    """An array-of-tables entry merged over its defaults; ``where`` is ``"name.i."``."""
    if not isinstance(item, dict):
        raise ConfigError(f"{where[:-1]} must be a table")
    unknown = set(item) - set(defaults)
    if unknown:
        raise ConfigError(f"unknown key '{where}{sorted(unknown)[0]}' (valid: {sorted(defaults)})")
    return {**defaults, **item}


def _choice(cfg: dict, key: str, where: str, options: tuple) -> str:
    v = cfg.get(key)
    if v not in options:
        raise ConfigError(f"{where}{key} must be one of {list(options)}, got {v!r}")
    return v


@dataclass
class PlateConfig:
    """A validated configuration. ``data`` is the full nested dict; ``base_dir`` resolves relative paths."""

    data: dict
    base_dir: Path = field(default_factory=Path.cwd)

    # ------------------------------------------------------------------ build
    @classmethod
    def load(cls, path: str | Path | None = None, overrides: list[str] | None = None) -> "PlateConfig":
        """Defaults, then the TOML file ``path`` (if any), then ``key=value`` overrides."""
        cfg = default_config()
        base = Path.cwd()
        if path is not None:
            path = Path(path)
            if not path.is_file():
                raise ConfigError(f"--config: no such file '{path}'")
            try:
                user = tomllib.loads(path.read_text())
            except tomllib.TOMLDecodeError as exc:
                raise ConfigError(f"--config '{path}': not valid TOML: {exc}") from exc
            cfg = merge(cfg, user)
            base = path.resolve().parent
        for item in overrides or []:
            if "=" not in item:
                raise ConfigError(f"--set '{item}': expected key=value, e.g. mesh.element_size=0.025")
            key, value = item.split("=", 1)
            probe = copy.deepcopy(cfg)
            set_dotted(probe, key.strip(), parse_value(value.strip()))
            cfg = probe
        out = cls(cfg, base)
        out.validate()
        return out

    @classmethod
    def from_dict(cls, user: dict, base_dir: str | Path | None = None) -> "PlateConfig":
        out = cls(merge(default_config(), user), Path(base_dir) if base_dir else Path.cwd())
        out.validate()
        return out

    def to_toml(self) -> str:
        """The full configuration as TOML text (stored in output files)."""
        return tomli_w.dumps(self.data)

    def digest(self) -> str:
        """SHA-256 of the canonical TOML text: identifies a configuration."""
        return hashlib.sha256(self.to_toml().encode()).hexdigest()

    # --------------------------------------------------------------- validate
    def validate(self) -> None:
        d = self.data
        g = d["geometry"]
        kind = _choice(g, "kind", "geometry.", ("rectangle", "mesh"))
        if kind == "rectangle":
            _num(g, "length_x", "geometry.", 0.0, True)
            _num(g, "length_y", "geometry.", 0.0, True)
            m = d["mesh"]
            _num(m, "element_size", "mesh.", 0.0, True)
            _num(m, "edge_size", "mesh.", 0.0, True)
            _num(m, "growth", "mesh.", 1.0)
        elif not isinstance(g.get("mesh_file"), str) or not g["mesh_file"]:
            raise ConfigError("geometry.mesh_file must be the path of a mesh file when geometry.kind = 'mesh'")
        self.laminate()
        b = d["boundary"]
        _choice(b, "default", "boundary.", EDGE_CONDITIONS)
        if not isinstance(b.get("edges"), dict):
            raise ConfigError("boundary.edges must be a table {boundary name = condition}")
        for name in b["edges"]:
            _choice(b["edges"], name, "boundary.edges.", EDGE_CONDITIONS)
        self.footprints()
        f = d["frequency"]
        start = _num(f, "start_hz", "frequency.", 0.0)
        stop = _num(f, "stop_hz", "frequency.", 0.0, True)
        step = _num(f, "step_hz", "frequency.", 0.0, True)
        if stop <= start:
            raise ConfigError(f"frequency.stop_hz ({stop}) must be greater than frequency.start_hz ({start})")
        if (stop - start) / step > 2_000_000:
            raise ConfigError("frequency.step_hz is too small: more than 2 million frequency points")
        dm = d["damping"]
        _choice(dm, "model", "damping.", DAMPING_MODELS)
        _num(dm, "ratio", "damping.", 0.0, hi=0.99)
        _num(dm, "loss_factor", "damping.", 0.0, hi=0.99)
        mo = d["modes"]
        _num(mo, "cutoff_factor", "modes.", 1.0)
        n = mo.get("min_modes")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError(f"modes.min_modes must be a positive integer, got {n!r}")
        for key in ("vtu", "png"):
            if not isinstance(d["output"].get(key), bool):
                raise ConfigError(f"output.{key} must be true or false, got {d['output'].get(key)!r}")

    # ---------------------------------------------------------------- objects
    def laminate(self) -> Laminate:
        lam = self.data["laminate"]
        preset = _choice(lam, "preset", "laminate.", ("ahsp", "custom"))
        shear_model = _choice(lam, "shear_model", "laminate.", ("auto", "sandwich", "correction_factor"))
        k = _num(lam, "shear_correction", "laminate.", 0.0, True, 1.0)
        layers_cfg = lam.get("layers")
        if not isinstance(layers_cfg, list):
            raise ConfigError("laminate.layers must be an array of tables")
        if preset == "ahsp":
            if layers_cfg:
                raise ConfigError("laminate.layers is given but laminate.preset = 'ahsp'; set preset = 'custom'")
            base = ahsp()
            return Laminate(base.layers, shear_model if shear_model != "auto" else base.shear_model, k)
        if not layers_cfg:
            raise ConfigError("laminate.preset = 'custom' needs at least one [[laminate.layers]] entry")
        layers = []
        for i, item in enumerate(layers_cfg):
            where = f"laminate.layers.{i}."
            vals = _entry(item, where, LAYER_KEYS)
            nums = {}
            for key in ("thickness", "E1", "E2", "G12", "G13", "G23"):
                nums[key] = _num(vals, key, where, 0.0, True)
            nums["rho"] = _num(vals, "rho", where, 0.0)
            nums["nu12"] = _num(vals, "nu12", where, -1.0, hi=0.9999)
            angle = _num(vals, "angle_deg", where)
            try:
                layers.append(Layer(angle=np.deg2rad(angle), name=str(vals["name"]), **nums))
            except ValueError as exc:
                raise ConfigError(f"{where[:-1]}: {exc}") from exc
        try:
            return Laminate(tuple(layers), shear_model, k)
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc

    def footprints(self) -> list[Footprint]:
        mounts = self.data.get("mounts")
        if not isinstance(mounts, list) or not mounts:
            raise ConfigError("mounts must be a non-empty array of tables [[mounts]] (name, shape, size, center)")
        out, names = [], set()
        for i, item in enumerate(mounts):
            where = f"mounts.{i}."
            vals = _entry(item, where, MOUNT_KEYS)
            name = vals["name"]
            if not isinstance(name, str) or not name or "+" in name:
                raise ConfigError(f"{where}name must be a non-empty string without '+', got {name!r}")
            if name in names:
                raise ConfigError(f"{where}name '{name}' is used by two mounts")
            names.add(name)
            shape = _choice(vals, "shape", where, SHAPES)
            size = _num(vals, "size", where, 0.0, True)
            c = vals["center"]
            if not (isinstance(c, list) and len(c) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in c)):
                raise ConfigError(f"{where}center must be [x, y] in m, got {c!r}")
            out.append(Footprint(name, shape, size, (float(c[0]), float(c[1]))))
        return out

    def edges(self, boundary_names: list[str]) -> dict[str, str]:
        """Condition of every named boundary of the mesh."""
        b = self.data["boundary"]
        for name in b["edges"]:
            if name not in boundary_names:
                raise ConfigError(
                    f"boundary.edges.{name}: the mesh has no boundary named '{name}' (it has {sorted(boundary_names)})"
                )
        return {name: b["edges"].get(name, b["default"]) for name in boundary_names}

    def mesh_path(self) -> Path:
        p = Path(self.data["geometry"]["mesh_file"])
        return p if p.is_absolute() else self.base_dir / p

    def frequency_hz(self) -> np.ndarray:
        f = self.data["frequency"]
        n = int(round((f["stop_hz"] - f["start_hz"]) / f["step_hz"]))
        return f["start_hz"] + f["step_hz"] * np.arange(n + 1)

    def damping(self) -> Damping:
        dm = self.data["damping"]
        value = dm["ratio"] if dm["model"] == "modal_ratio" else dm["loss_factor"]
        return Damping(dm["model"], float(value))

    def cutoff_hz(self) -> float:
        return self.data["modes"]["cutoff_factor"] * self.data["frequency"]["stop_hz"]

"""CMG parameter set: typed, validated, TOML in and out, dotted-key overrides.

Every quantity is SI (kg, m, N/m, N m/rad, s, rad) except ``speed_rpm`` [rpm].
Keys are dotted paths, e.g. ``"flywheel.mass"``, ``"imbalance.static"``,
``"speed_rpm"``. Defaults (docs/design.md section 6) ship as ``cmg/defaults.toml``.
"""

from __future__ import annotations

import functools

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, Mapping

from common.files import read_toml

__all__ = [
    "Flywheel",
    "Bearings",
    "RigidBody",
    "Servo",
    "Imbalance",
    "CMGParams",
]

# rule names: "pos" (> 0), "nonneg" (>= 0), "any" (finite)
_RULE_TEXT = {"pos": "> 0", "nonneg": ">= 0", "any": "finite"}


def _q(unit: str, rule: str, doc: str) -> Any:
    """Dataclass field holding a float with its unit, range rule and meaning."""
    return field(metadata={"unit": unit, "rule": rule, "doc": doc})


def _check_number(key: str, value: Any, unit: str, rule: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(
            f"CMG parameter '{key}' must be a number in {unit} ({_RULE_TEXT[rule]}), "
            f"got {value!r}"
        )
    x = float(value)
    ok = math.isfinite(x) and (
        rule == "any" or (rule == "pos" and x > 0.0) or (rule == "nonneg" and x >= 0.0)
    )
    if not ok:
        raise ValueError(
            f"CMG parameter '{key}' must be {_RULE_TEXT[rule]} [{unit}], got {value!r}"
        )
    return x


class _Section:
    """Mixin: validate numeric fields; ``_name`` prefixes errors when built alone."""

    _name: ClassVar[str] = "section"

    def __post_init__(self) -> None:
        self._validate(self._name)

    def _validate(self, prefix: str) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            v = _check_number(
                f"{prefix}.{f.name}", getattr(self, f.name), f.metadata["unit"], f.metadata["rule"]
            )
            object.__setattr__(self, f.name, v)
        self._check_extra(prefix)

    def _check_extra(self, prefix: str) -> None:
        """Cross-field checks (override)."""


def _check_principal(key: str, i: tuple[float, float, float]) -> None:
    """Principal inertias of a real body obey the triangle inequalities."""
    a, b, c = i
    tol = 1e-12 * (a + b + c)
    if a > b + c + tol or b > a + c + tol or c > a + b + tol:
        raise ValueError(
            f"CMG parameter '{key}': principal inertias {i} kg m^2 are not physical "
            "(each must be <= the sum of the other two)"
        )


@dataclass(frozen=True)
class Flywheel(_Section):
    """Axisymmetric flywheel (spins about zg)."""

    mass: float = _q("kg", "pos", "flywheel mass m_f")
    inertia_transverse: float = _q("kg m^2", "pos", "transverse inertia I_t about xg, yg")
    inertia_polar: float = _q("kg m^2", "pos", "polar inertia I_p about zg")

    _name = "flywheel"

    def _check_extra(self, prefix: str) -> None:
        _check_principal(
            f"{prefix}.inertia_polar",
            (self.inertia_transverse, self.inertia_transverse, self.inertia_polar),
        )


@dataclass(frozen=True)
class Bearings(_Section):
    """One bearing of a symmetric pair at +-half_span along the shaft axis."""

    radial_stiffness: float = _q("N/m", "nonneg", "radial stiffness k_r of each bearing")
    axial_stiffness: float = _q("N/m", "nonneg", "axial stiffness k_a of each bearing")
    half_span: float = _q("m", "pos", "distance d from the rotor COM to each bearing")

    _name = "bearings"


@dataclass(frozen=True)
class Servo(_Section):
    """Gimbal servo as a torsional spring about y."""

    stiffness: float = _q("N m/rad", "nonneg", "servo dynamic stiffness k_s")
    _name = "servo"


@dataclass(frozen=True)
class RigidBody(_Section):
    """Rigid body with principal inertias about its COM along the body frame axes
    (gimbal: xg, yg = gimbal axis, zg; bracket: frame-0 axes)."""

    mass: float = _q("kg", "pos", "mass")
    inertia_x: float = _q("kg m^2", "pos", "principal inertia about x")
    inertia_y: float = _q("kg m^2", "pos", "principal inertia about y (gimbal axis)")
    inertia_z: float = _q("kg m^2", "pos", "principal inertia about z")
    _name = "body"

    def _check_extra(self, prefix: str) -> None:
        _check_principal(f"{prefix}.inertia_*", (self.inertia_x, self.inertia_y, self.inertia_z))


@dataclass(frozen=True)
class Imbalance(_Section):
    """Flywheel mass imbalance (docs/design.md section 4, forcing)."""

    static: float = _q("kg m", "nonneg", "static imbalance U_s")
    dynamic: float = _q("kg m^2", "nonneg", "dynamic imbalance U_d")
    static_phase_rad: float = _q("rad", "any", "static imbalance phase phi_s")
    dynamic_phase_rad: float = _q("rad", "any", "dynamic imbalance phase phi_d")

    _name = "imbalance"


_SECTIONS: dict[str, type] = {
    "flywheel": Flywheel,
    "flywheel_bearings": Bearings,
    "gimbal": RigidBody,
    "gimbal_bearings": Bearings,
    "servo": Servo,
    "bracket": RigidBody,
    "imbalance": Imbalance,
}
_SCALARS: dict[str, tuple[str, str, str]] = {
    "speed_rpm": ("rpm", "nonneg", "flywheel spin speed"),
    "com_height": ("m", "nonneg", "COM height l above the mounting surface (c1 to c2)"),
    "damping_beta": ("s", "nonneg", "stiffness-proportional damping c = beta k of every spring"),
}


def _make_section(name: str, values: Mapping[str, Any]) -> Any:
    cls = _SECTIONS[name]
    obj = cls.__new__(cls)
    for k, v in values.items():
        object.__setattr__(obj, k, v)
    obj._validate(name)  # errors name the section key, e.g. "gimbal.mass"
    return obj


@dataclass(frozen=True)
class CMGParams:
    """Complete CMG parameter set (frozen). Build with :meth:`default`,
    :meth:`from_toml` or :meth:`with_overrides`; never mutate."""

    flywheel: Flywheel
    flywheel_bearings: Bearings
    gimbal: RigidBody
    gimbal_bearings: Bearings
    servo: Servo
    bracket: RigidBody
    imbalance: Imbalance
    speed_rpm: float
    com_height: float
    damping_beta: float

    def __post_init__(self) -> None:
        for name, cls in _SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise TypeError(f"CMG parameter section '{name}' must be a {cls.__name__}")
        for key, (unit, rule, _) in _SCALARS.items():
            object.__setattr__(self, key, _check_number(key, getattr(self, key), unit, rule))

    # -- construction -------------------------------------------------------
    @classmethod
    def default(cls) -> "CMGParams":
        """The project defaults (cmg/defaults.toml = the table of docs/design.md section 6), read and checked
        once per process (the parameters are immutable, so every caller may share them)."""
        return _defaults(cls)

    @classmethod
    def from_toml(cls, path: str | Path) -> "CMGParams":
        """Load a TOML file; keys it does not give take the defaults."""
        p = Path(path)
        data, _ = read_toml(p, "--cmg", hint="give a TOML file with keys as in cmg/defaults.toml")
        return cls._from_nested(data, base=cls.default(), source=str(p))

    @classmethod
    def load(cls, path: str | Path | None = None, overrides: Mapping[str, Any] | None = None,
             source: str = "--set") -> "CMGParams":
        """The defaults, or the TOML file ``path`` (missing keys take the defaults), then ``overrides``
        (dotted keys, e.g. ``{"speed_rpm": 8000}``; ``source`` names them in error messages)."""
        params = cls.from_toml(path) if path is not None else cls.default()
        return params.with_overrides(overrides, source=source) if overrides else params

    @classmethod
    def from_toml_str(cls, text: str) -> "CMGParams":
        """Like :meth:`from_toml` from a string (e.g. a stored provenance record)."""
        return cls._from_nested(tomllib.loads(text), base=cls.default(), source="<string>")

    @classmethod
    def _from_nested(
        cls, data: Mapping[str, Any], base: "CMGParams | None", source: str
    ) -> "CMGParams":
        flat: dict[str, Any] = {}
        for k, v in data.items():
            if isinstance(v, Mapping):
                for k2, v2 in v.items():
                    flat[f"{k}.{k2}"] = v2
            else:
                flat[k] = v
        if base is None:
            missing = sorted(set(cls.valid_keys()) - set(flat))
            if missing:
                raise ValueError(f"{source}: missing CMG parameters {missing}")
            return cls._build(flat, source)
        return base.with_overrides(flat, source=source)

    @classmethod
    def _build(cls, flat: Mapping[str, Any], source: str) -> "CMGParams":
        cls._check_keys(flat, source)
        sections = {
            name: _make_section(
                name,
                {f.name: flat[f"{name}.{f.name}"] for f in fields(sec)},
            )
            for name, sec in _SECTIONS.items()
        }
        return cls(**sections, **{k: flat[k] for k in _SCALARS})

    @classmethod
    def _check_keys(cls, flat: Mapping[str, Any], source: str) -> None:
        valid = cls.valid_keys()
        unknown = [k for k in flat if k not in valid]
        if unknown:
            raise KeyError(
                f"{source}: unknown CMG parameter {unknown[0]!r}; valid keys: {', '.join(valid)}"
            )

    @classmethod
    def valid_keys(cls) -> tuple[str, ...]:
        """All dotted keys, in file order."""
        keys = list(_SCALARS)
        for name, sec in _SECTIONS.items():
            keys += [f"{name}.{f.name}" for f in fields(sec)]
        return tuple(keys)

    @classmethod
    def describe_keys(cls) -> dict[str, tuple[str, str, str]]:
        """Dotted key -> (unit, allowed range, meaning)."""
        out = {k: (u, _RULE_TEXT[r], d) for k, (u, r, d) in _SCALARS.items()}
        for name, sec in _SECTIONS.items():
            for f in fields(sec):
                m = f.metadata
                out[f"{name}.{f.name}"] = (m["unit"], _RULE_TEXT[m["rule"]], m["doc"])
        return out

    # -- derived / export ---------------------------------------------------
    def to_dict(self) -> dict[str, float]:
        """Flat dotted-key dictionary of every value."""
        out = {k: getattr(self, k) for k in _SCALARS}
        for name in _SECTIONS:
            sec = getattr(self, name)
            for f in fields(sec):
                out[f"{name}.{f.name}"] = getattr(sec, f.name)
        return out

    def with_overrides(self, overrides: Mapping[str, Any], source: str = "overrides") -> "CMGParams":
        """New parameter set with dotted keys replaced, e.g. ``{"flywheel.mass": 5.2}``.
        An unknown key raises ``KeyError`` naming it and listing the valid keys."""
        self._check_keys(overrides, source)
        flat = self.to_dict()
        flat.update(overrides)
        return self._build(flat, source)

    def to_toml_str(self) -> str:
        """Full configuration as TOML text (round-trips through :meth:`from_toml_str`)."""
        desc = self.describe_keys()
        lines = ["# CMG parameters (SI units, radians; speed in rpm)"]
        for k in _SCALARS:
            lines.append(f"{k} = {getattr(self, k)!r}  # [{desc[k][0]}] {desc[k][2]}")
        for name in _SECTIONS:
            lines += ["", f"[{name}]"]
            sec = getattr(self, name)
            for f in fields(sec):
                key = f"{name}.{f.name}"
                lines.append(f"{f.name} = {getattr(sec, f.name)!r}  # [{desc[key][0]}] {desc[key][2]}")
        return "\n".join(lines) + "\n"

    @property
    def spin_rad_s(self) -> float:
        """Flywheel spin speed W [rad/s] from ``speed_rpm``."""
        return self.speed_rpm * 2.0 * math.pi / 60.0

    def replace(self, **changes: Any) -> "CMGParams":
        """``dataclasses.replace`` with validation (sections or scalars)."""
        return dataclasses.replace(self, **changes)


@functools.lru_cache(maxsize=None)
def _defaults(cls: type) -> CMGParams:
    """`CMGParams.default` of ``cls`` (parsed once: a study asks for it once per case)."""
    text = resources.files("cmg").joinpath("defaults.toml").read_text(encoding="utf-8")
    return cls._from_nested(tomllib.loads(text), base=None, source="cmg/defaults.toml")

"""Where a study's results live: a journal of finished cases and the consolidated ``study.h5``.

Study folder layout:

- ``study.toml``: the study file as given; ``manifest.json``: its digest,
  the number of cases and the varied keys (a resume checks them);
- ``journal/part_<first id>.npz``: one file per finished task (a chunk of
  cases, done or failed), written atomically by the client as each result
  arrives, so a killed study loses at most the chunks in flight; each part
  holds ``content_sha256``, the SHA-256 of its arrays (name, dtype, shape,
  bytes: the rule of the plate files), and a part that does not match it, has
  none, cannot be read without pickles or holds arrays of the wrong kind or
  shape is refused by name (`read_part`); ``journal/plate_<digest>.json``: one per plate build;
- ``study.h5``: every case in one HDF5 file (written atomically at the end of
  each run, also after a resume): the case table and the outputs, NaN for
  failed cases; named dimensions (netCDF-4 / xarray-readable).
"""

from __future__ import annotations

import hashlib
import json
import zipfile
import zlib
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from common.files import atomic_write
from common.h5layout import Coord, LayoutWriter, Var, index_coord
from common.quantities import ACCEL_LABELS, ACCEL_UNITS, LOAD_LABELS, LOAD_UNITS

from .spec import OUTPUTS, StudyError, StudySpec



SCHEMA = "cmgplate.study"
SCHEMA_VERSION = 1

# output name -> (dims after "case", units, description)
OUTPUT_SPECS: dict[str, tuple[tuple[str, ...], str, str]] = {
    "table5_flexible": (("load",), "N, N, N, N m, N m, N m", "mean reaction-load amplitude over the gimbal angles, flexible plate"),
    "table5_rigid": (("load",), "N, N, N, N m, N m, N m", "mean reaction-load amplitude over the gimbal angles, rigid base"),
    "table5_ratio": (("load",), "1", "flexible / rigid mean reaction-load amplitude"),
    "load_flexible": (("gimbal_angle", "load"), "N, N, N, N m, N m, N m", "complex reaction load at the fundamental, flexible plate"),
    "load_rigid": (("gimbal_angle", "load"), "N, N, N, N m, N m, N m", "complex reaction load at the fundamental, rigid base"),
    "accel_flexible": (("gimbal_angle", "accel"), "m/s^2, m/s^2, m/s^2, rad/s^2, rad/s^2, rad/s^2", "complex mount acceleration at the fundamental, coupled"),
    "accel_traditional": (("gimbal_angle", "accel"), "m/s^2, m/s^2, m/s^2, rad/s^2, rad/s^2, rad/s^2", "mount acceleration, blocked loads on the bare plate"),
    "accel_mean_amplitude": (("accel",), "m/s^2, m/s^2, m/s^2, rad/s^2, rad/s^2, rad/s^2", "mean coupled mount acceleration amplitude over the gimbal angles"),
    "natural_frequency_hz": (("gimbal_angle", "mode"), "Hz", "coupled natural frequencies of the CMG on the plate (NaN padded)"),
    "damping_ratio": (("gimbal_angle", "mode"), "1", "damping ratios of the coupled modes (NaN padded)"),
    "isolation_force_max": ((), "N", "largest force amplitude on the plate at the 1x line over the gimbal angles (isolated CMG)"),
    "isolation_margin_db": ((), "dB", "margin 20 log10(analysis.force_limit / isolation_force_max)"),
    "isolation_lowest_hz": ((), "Hz", "lowest mode of the CMG on its isolator over a rigid base at the operating speed"),
    "isolation_deflection": ((), "m", "largest static top translation of the isolator under analysis.launch_g"),
    "isolation_feasible": ((), "1", "1 where margin >= required_margin_db, lowest mode >= min_frequency_hz and "
                                    "deflection <= max_deflection, else 0"),
    "jitter_given": (("line", "response_point", "quantity"), "m/s^2, m/s^2, m/s^2, rad, rad, rad",
                     "response-point amplitude, all CMGs with their given imbalance phases"),
    "jitter_worst_phase": (("line", "response_point", "quantity"), "m/s^2, m/s^2, m/s^2, rad, rad, rad",
                           "response-point amplitude, worst case over the CMGs' relative phases"),
    "jitter_envelope_max": (("line", "response_point", "quantity"), "m/s^2, m/s^2, m/s^2, rad, rad, rad",
                            "largest response-point amplitude over the gimbal-angle envelope (given phases)"),
    "disturbance_h": (("harmonic_line",), "1", "harmonic number h of each line of study.disturbance_file"),
    "disturbance_frequency_hz": (("harmonic_line",), "Hz", "line frequency h x the case's speed"),
    "disturbance_load_max": (("harmonic_line", "load"), "N, N, N, N m, N m, N m",
                             "largest mount-load amplitude over the gimbal angles per harmonic line of "
                             "study.disturbance_file (NaN: above the plate file's top frequency)"),
}
assert set(OUTPUTS) == {"table5", "fundamental_loads", "mount_accel", "natural_frequencies", "jitter", "isolation"}
FIXED_DIMS = {"load": 6, "accel": 6, "quantity": 6}  # lengths every case shares; gimbal_angle: the study's angles
DIGEST_KEY = "content_sha256"


def part_digest(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 of a journal part's arrays (sorted names; name, dtype, shape and bytes of each)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"\0{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _part_error(path: Path, what: str) -> StudyError:
    return StudyError(f"journal part '{path}' {what}; delete that file and run again with --resume to recompute "
                      "its cases (the other finished cases are kept)")


def read_part(path: str | Path, n_angles: int | None = None) -> dict[str, np.ndarray]:
    """The arrays of one journal part, checked: readable without pickles, its content hash, case ids, each case's
    metadata and outputs (known names, numeric, the dimensions of `OUTPUT_SPECS`; ``n_angles`` gimbal angles if
    given). Raises StudyError naming the part and what to do."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except ValueError as exc:
        if "allow_pickle" in str(exc):
            raise _part_error(path, "holds Python objects (pickles), which the study never writes") from None
        raise _part_error(path, f"is damaged ({exc})") from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error, KeyError) as exc:
        raise _part_error(path, f"is damaged ({type(exc).__name__}: {exc})") from None
    stored = arrays.pop(DIGEST_KEY, None)
    if stored is None:
        raise _part_error(path, f"has no content hash ({DIGEST_KEY}): it was not written by this version of the study")
    if str(stored) != part_digest(arrays):
        raise _part_error(path, "does not match its content hash: it was changed after the study wrote it")
    ids = arrays.get("case_ids")
    if ids is None or ids.ndim != 1 or ids.dtype.kind not in "iu" or ids.size == 0 or np.any(ids < 0):
        raise _part_error(path, "has no valid case_ids (a 1-D array of case numbers)")
    for i in (int(c) for c in ids):
        meta = arrays.get(f"c{i}_meta")
        try:
            doc = json.loads(str(meta)) if meta is not None and meta.ndim == 0 and meta.dtype.kind == "U" else None
        except ValueError:
            doc = None
        if not (isinstance(doc, dict) and doc.get("status") in ("done", "failed")
                and {"error", "wall_time_s", "plate_digest"} <= set(doc)):
            raise _part_error(path, f"has no valid metadata for case {i}")
    known = {f"c{int(i)}_meta" for i in ids} | {"case_ids"}
    for k, a in arrays.items():
        if k in known:
            continue
        case, _, name = k.partition("_out_")
        if not (case[:1] == "c" and case[1:].isdigit() and int(case[1:]) in set(ids.tolist()) and name in OUTPUT_SPECS):
            raise _part_error(path, f"holds an unknown array '{k}'")
        dims = OUTPUT_SPECS[name][0]
        want = [FIXED_DIMS.get(d, n_angles if d == "gimbal_angle" else None) for d in dims]
        if (a.dtype.kind not in "fc" or a.ndim != len(dims)
                or any(w is not None and n != w for n, w in zip(a.shape, want))):
            raise _part_error(path, f"holds '{k}' with shape {a.shape} and type {a.dtype}, expected "
                                    f"({', '.join(d if w is None else str(w) for d, w in zip(dims, want))}) numbers")
    return arrays


class StudyStore:
    """The study folder ``root`` (see module docstring)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.journal = self.root / "journal"

    # ------------------------------------------------------------- lifecycle
    def check(self, spec: StudySpec, resume: bool) -> None:
        """Refuse a folder that cannot hold this study (before anything is written)."""
        if self.root.exists() and not self.root.is_dir():
            raise StudyError(f"--out '{self.root}' is a file; expected a folder for the study")
        check_location(self.root)
        mpath = self.root / "manifest.json"
        if mpath.is_file():
            if not resume:
                raise StudyError(f"'{self.root}' already holds a study: pass --resume to continue it, "
                                 "or choose another --out")
            try:
                old = json.loads(mpath.read_text())
            except json.JSONDecodeError as exc:
                raise StudyError(f"'{mpath}' is damaged ({exc}); remove the folder to start again") from exc
            if not isinstance(old, dict) or old.get("spec_digest") != spec.digest():
                raise StudyError(f"--resume: the study file differs from the one the study in '{self.root}' "
                                 "was started with; use another --out for a new study")
            self.journal_entries(len(spec.angles_deg))  # every part checked before anything runs
        elif resume:
            raise StudyError(f"--resume: '{self.root}' holds no study to resume")
        elif self.root.is_dir() and any(self.root.iterdir()):
            raise StudyError(f"--out '{self.root}' is not empty and holds no study; choose an empty or new folder")

    def open(self, spec: StudySpec, n_cases: int, resume: bool) -> set[int]:
        """Prepare the folder (after `check`); returns the ids of the cases already finished."""
        self.check(spec, resume)
        manifest = {"schema": SCHEMA, "spec_digest": spec.digest(), "n_cases": n_cases,
                    "varied_keys": list(spec.varied_keys)}
        mpath = self.root / "manifest.json"
        if mpath.is_file():
            return self.finished_ids(len(spec.angles_deg))
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            self.journal.mkdir(exist_ok=True)
            atomic_write(self.root / "study.toml", lambda t: Path(t).write_text(spec.source_toml))
            atomic_write(mpath, lambda t: Path(t).write_text(json.dumps(manifest, indent=1)))
        except OSError as exc:
            raise StudyError(f"--out '{self.root}': cannot create the study folder ({exc.strerror or exc})") from None
        return set()

    def finished_ids(self, n_angles: int | None = None) -> set[int]:
        return set(self.journal_entries(n_angles))

    def journal_entries(self, n_angles: int | None = None) -> dict[int, Path]:
        """Case id -> the journal part that holds it (every part checked by `read_part`)."""
        return {i: p for i, (p, _) in self._parts(n_angles).items()}

    def _parts(self, n_angles: int | None = None) -> dict[int, tuple[Path, dict[str, np.ndarray]]]:
        """Case id -> (the journal part that holds it, that part's checked arrays); each part read once."""
        out: dict[int, tuple[Path, dict[str, np.ndarray]]] = {}
        for p in sorted(self.journal.glob("part_*.npz")):
            z = read_part(p, n_angles)
            for i in z["case_ids"]:
                out[int(i)] = (p, z)
        return out

    # --------------------------------------------------------------- journal
    def record_cases(self, results: list[dict[str, Any]], plate_digest: dict[int, str]) -> Path:
        """Write one finished chunk of cases (done or failed) as one journal part, atomically."""
        arrays: dict[str, np.ndarray] = {"case_ids": np.array([r["case_id"] for r in results], dtype=np.int64)}
        for r in results:
            i = r["case_id"]
            meta = {"status": r["status"], "error": r["error"], "wall_time_s": float(r["wall_time_s"]),
                    "plate_digest": plate_digest.get(i, "")}
            arrays[f"c{i}_meta"] = np.array(json.dumps(meta))
            arrays.update({f"c{i}_out_{k}": np.asarray(v) for k, v in r["outputs"].items()})
        arrays[DIGEST_KEY] = np.array(part_digest(arrays))

        def write(tmp: str) -> None:
            with open(tmp, "wb") as f:
                np.savez(f, **arrays)

        first = min(r["case_id"] for r in results)
        try:
            return atomic_write(self.journal / f"part_{first:06d}.npz", write)
        except OSError as exc:
            raise StudyError(f"cannot write the journal part for cases from {first} in '{self.journal}' "
                             f"({exc.strerror or exc}); the finished cases are kept: continue with --resume") from None

    def record_plate(self, info: dict[str, Any]) -> None:
        if info.get("digest"):
            atomic_write(self.journal / f"plate_{info['digest']}.json",
                                lambda t: Path(t).write_text(json.dumps(info)))

    def plates(self) -> list[dict]:
        return [json.loads(p.read_text()) for p in sorted(self.journal.glob("plate_*.json"))]

    # ----------------------------------------------------------- consolidate
    def consolidate(self, spec: StudySpec, cases: list[dict[str, Any]]) -> Path:
        """Write ``study.h5`` from the journal (atomic); cases not finished are 'pending'.

        ``cases`` are the case inputs (``runner.case_inputs``): their ``values`` fill the case table.
        """
        n = len(cases)
        status = np.full(n, "pending", dtype=object)
        error = np.full(n, "", dtype=object)
        wall = np.full(n, np.nan)
        digest = np.full(n, "", dtype=object)
        outputs: dict[str, list] = {}
        for i, (_, z) in sorted(self._parts(len(spec.angles_deg)).items()):
            if i < n:
                meta = json.loads(str(z[f"c{i}_meta"]))
                status[i], error[i], wall[i], digest[i] = (meta["status"], meta["error"], meta["wall_time_s"],
                                                           meta["plate_digest"])
                prefix = f"c{i}_out_"
                for k in z:
                    if k.startswith(prefix):
                        outputs.setdefault(k[len(prefix):], [None] * n)[i] = z[k]
        path = self.root / "study.h5"

        def write(tmp: str) -> None:
            with h5py.File(tmp, "w") as f:
                f.attrs.update(schema=SCHEMA, schema_version=SCHEMA_VERSION, study_name=spec.name,
                               method=spec.method, seed=spec.seed, study_toml=spec.source_toml,
                               spec_digest=spec.digest())
                w = LayoutWriter(f)
                for coord, values in _coords(n, spec):
                    w.add_coord(coord, values)
                w.var(Var("status", ("case",), "", "done, failed or pending"), status.astype(str))
                w.var(Var("error", ("case",), "", "error message of a failed case"), error.astype(str))
                w.var(Var("wall_time_s", ("case",), "s", "analysis wall time of the case (plate builds excluded)"), wall)
                w.var(Var("plate_digest", ("case",), "", "SHA-256 of the case's plate configuration"), digest.astype(str))
                for key in spec.varied_keys:
                    _case_values(w, key, [c["values"].get(key) for c in cases])
                for name, items in outputs.items():
                    if all(a is None for a in items):
                        continue
                    dims, units, desc = OUTPUT_SPECS[name]
                    data = _stack(items)
                    for d, size in zip(dims, data.shape[1:]):
                        if d not in w.coords:
                            w.add_coord(index_coord(d, f"{d} number"), np.arange(size))
                    w.var(Var(name, ("case", *dims), units, desc), data)

        atomic_write(path, write)
        return path


def check_location(root: Path, option: str = "--out", what: str = "the study folder") -> None:
    """Refuse a folder that cannot be created or written: its nearest existing ancestor is not a writable folder."""
    import os

    root = Path(root)
    p = root
    while not p.exists() and p != p.parent:
        p = p.parent
    if not p.is_dir():
        raise StudyError(f"{option} '{root}': cannot create {what}: '{p}' is a file, not a folder")
    if not os.access(p, os.W_OK | os.X_OK):
        raise StudyError(f"{option} '{root}': '{p}' is not writable; choose another folder")


def _coords(n: int, spec: StudySpec) -> list[tuple[Coord, np.ndarray]]:
    return [
        (index_coord("case", "case number (row of the case table)"), np.arange(n)),
        (Coord("gimbal_angle", "deg", "gimbal angle theta"), np.asarray(spec.angles_deg)),
        (Coord("load", "", "reaction-load component (plate axes, load of the CMG on the plate)", LOAD_UNITS),
         np.array(LOAD_LABELS)),
        (Coord("accel", "", "mount acceleration component (plate axes)", ACCEL_UNITS),
         np.array(ACCEL_LABELS)),
        (Coord("quantity", "", "response-point quantity: acceleration (plate axes) and angular displacement",
               ("m/s^2", "m/s^2", "m/s^2", "rad", "rad", "rad")), np.array(["ax", "ay", "az", "thx", "thy", "thz"])),
    ]


def _stack(items: list) -> np.ndarray:
    """Per-case arrays (None for failed/pending) as one array, NaN padded along the last axis."""
    present = [np.asarray(a) for a in items if a is not None]
    shape = list(present[0].shape)
    for a in present:
        shape = [max(s, t) for s, t in zip(shape, a.shape)]
    dtype = np.result_type(*present, np.float64)
    out = np.full((len(items), *shape), np.nan, dtype=dtype)
    for i, a in enumerate(items):
        if a is not None:
            a = np.asarray(a)
            out[(i, *tuple(slice(0, s) for s in a.shape))] = a
    return out


def _case_values(w: LayoutWriter, key: str, vals: list) -> None:
    """The values of one varied key as a case-table variable ``value_<key>`` (dots written ``__``)."""
    name = f"value_{key.replace('.', '__')}"
    desc = f"varied key {key} (empty or NaN: not set in this case)"
    sample = next((v for v in vals if v is not None), None)
    if isinstance(sample, (str, bool)):
        w.var(Var(name, ("case",), "", desc, {"key": key}), np.array(["" if v is None else str(v) for v in vals]))
    elif isinstance(sample, (tuple, list)):
        k = len(sample)
        arr = np.full((len(vals), k), np.nan)
        for i, v in enumerate(vals):
            if v is not None:
                arr[i, : len(v)] = v
        dim = f"{name}_component"
        w.add_coord(index_coord(dim, f"component of {key}"), np.arange(k))
        w.var(Var(name, ("case", dim), "", desc, {"key": key}), arr)
    else:
        w.var(Var(name, ("case",), "", desc, {"key": key}),
              np.array([np.nan if v is None else float(v) for v in vals]))

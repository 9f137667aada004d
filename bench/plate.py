"""Plate benchmark: ``python bench/plate.py [--meshes coarse,default,mixed,fine] [--direct-mesh coarse]``
``python bench/plate.py --pyramid [--against REV,REV] [--repeat N]``, ``--pyramid-command [--against REV]
[--eigensolvers arpack]``, ``--deflate``, ``--sensor`` and ``--rank``.

``--pyramid-command``: the whole command ``python -m pipelines.build_plate
--config pipelines/clusters/pyramid4_plate.toml`` (plate file, VTU, PNG) of
this tree, of this tree with ``CMGPLATE_EIGENSOLVER`` forced to each of
``--eigensolvers`` (e.g. ``arpack``: the eigen solver's share) and of each
``--against`` revision (``git archive`` of ``fem``, ``common`` and
``pipelines``), alternating, ``--repeat`` runs each: wall seconds of the
process, user + system CPU seconds (children included), the command's own
wall and CPU times per step of the fastest run, and whether the plate files
hold the same arrays (``content_sha256``; if not, the largest relative
difference per dataset).

``--deflate``: zlib's level 1 against ISA-L's (``common.h5layout.deflate``)
on the shuffled 1 MiB chunks of the pyramid plate file's large arrays: time
on one thread and stored size.

``--sensor``: the default plate without response points, with a 0.08 m
star-tracker sensor point at (0.8, 0.3) m, and with the same point as a rigid
footprint: f1, the mount static stiffness and the largest change of the mount
FRF (docs/plate.md, response points).

``--rank``: the pivot test of `fem.solvers.check_nonsingular` (Rayleigh
quotient over the largest ``K_ii / M_ii``) on 1 and 50 mm aluminium panels,
free, partly supported (one simply supported edge) and cantilevered, on two
meshes: singular plates against a valid thin cantilever (docs/plate.md).

``--pyramid``: the shipped 4-mount, 3-point pyramid plate
(pipelines/clusters/pyramid4_plate.toml, default mesh) built by this tree and
by the code of each ``--against`` revision (``git archive`` of ``fem`` and
``common`` into a temporary folder), alternating, in the same invocation:
best wall time of ``--repeat`` builds, the CPU seconds of the build process and
of its forked child, the steps, and the largest differences of the results
(modes, mount FRF, point FRF, Craig-Bampton receptance at 300 Hz) against
this tree. Default revisions: ``72cb2d0`` (before issue 20: response points
were rigid footprints; a second, fixed-interface eigen solve for the
Craig-Bampton model) and ``f4f86d1`` (sensor points, still the
fixed-interface eigen solve). On a loaded machine the CPU seconds are the
better guide to the quiet wall time (the load average is printed).

For each mesh, in its own subprocess (so that peak memory is per run), and
in the same invocation:

- ``pardiso``, ``cholmod``: the build as shipped with a sparse Cholesky (MKL
  PARDISO through ``fem/pardiso.py``, or CHOLMOD from cholespy; whichever are
  installed), one factorization of ``K - sigma M`` shared by the eigen solve
  and the static solutions (which run in a forked child beside the eigen
  solve); the Craig-Bampton model is the Ritz reduction on the retained modes
  and the static solutions (no second eigen solve);
- ``superlu``: the same algorithm with the SuperLU fallback (symmetric mode);
- ``baseline``: the previous recipe, a general SuperLU (COLAMD) factorization
  for each of the eigen solve, the static solve and the Craig-Bampton
  interior solve, plus a second factorization and eigen solve for the
  fixed-interface modes (coarse and default meshes only: minutes on the fine one).

Meshes: ``coarse``, ``default`` (the built-in graded rectangle), ``fine``, ``free`` (the default mesh free-free: 6 rigid-body modes, inertia-relief residual), and
``mixed``: the default mesh with every 5th quad cut into two triangles and
read back from a gmsh file, so every cell is split through its edge
midpoints (the conforming conversion of mixed meshes): its row against the
``default`` row is the price of a mixed-element mesh.

It prints the DOFs, the wall time of every step, the peak resident memory,
the speed-up against the baseline and the largest differences of the
results (frequencies, mount FRF, Craig-Bampton matrices) between the runs.
With ``--direct-mesh`` it also compares the modal-plus-residual FRF with the
direct harmonic solve on the full 0-300 Hz / 0.0625 Hz grid (slow: about a
millisecond per frequency and DOF thousand).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import load, machine

ROOT = Path(__file__).resolve().parent.parent
MESHES = {
    "coarse": ["mesh.element_size=0.1", "mesh.edge_size=0.02"],
    "default": [],
    "fine": ["mesh.element_size=0.025", "mesh.edge_size=0.002", "mesh.growth=1.2"],
    "mixed": None,  # a file, written by mixed_mesh_overrides()
    "free": ['boundary.default="free"'],  # default mesh, free-free: 6 rigid-body modes, inertia-relief residual
}


def mixed_mesh_overrides() -> list[str]:
    """The default rectangle with every 5th quad cut into 2 triangles, as a gmsh file (outline unnamed: clamped)."""
    import meshio

    from fem.build import make_mesh
    from fem.config import PlateConfig

    m = make_mesh(PlateConfig.load())
    q = m.t.T
    cut = np.arange(len(q)) % 5 == 0
    tri = np.vstack([q[cut][:, [0, 1, 2]], q[cut][:, [0, 2, 3]]])
    path = Path(tempfile.mkdtemp()) / "mixed.msh"
    cells = [("quad", q[~cut]), ("triangle", tri)]
    tags = [np.ones(len(c), dtype=int) for _, c in cells]
    meshio.write(path, meshio.Mesh(np.column_stack([m.p.T, np.zeros(m.p.shape[1])]), cells,
                                   cell_data={"gmsh:physical": tags, "gmsh:geometrical": tags}),
                 file_format="gmsh22", binary=False)
    return ['geometry.kind="mesh"', f'geometry.mesh_file="{path}"']
BASELINE_MESHES = ("coarse", "default")
STEPS = ("assembly", "factorization", "eigen", "frf", "craig_bampton", "craig_bampton_wait", "static")
PYRAMID = ROOT / "pipelines" / "clusters" / "pyramid4_plate.toml"
AGAINST = "72cb2d0,f4f86d1"


def baseline_build(cfg):
    """The pre-`fem.solvers` build: a separate general sparse LU for every solve."""
    import scipy.sparse.linalg as spla

    from fem.build import CraigBampton, make_mesh
    from fem.frf import modal_frf
    from fem.modal import Modes
    from fem.model import PlateModel

    def modes_lu(K, M, cutoff_hz, min_modes):
        n = K.shape[0]
        sigma = -((2.0 * np.pi) ** 2)
        lu = spla.splu((K - sigma * M).tocsc())
        op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
        k = min(min_modes, n - 2)
        while True:
            vals, vecs = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", OPinv=op,
                                    ncv=min(n - 1, max(2 * k + 1, k + 40)), tol=1e-12)
            order = np.argsort(vals)
            vals, vecs = vals[order], vecs[:, order]
            if np.sqrt(max(vals[-1], 0)) / (2 * np.pi) >= cutoff_hz or k >= n - 2:
                break
            k = min(2 * k, n - 2)
        keep = np.sqrt(np.maximum(vals, 0)) / (2 * np.pi) <= cutoff_hz
        keep[:min_modes] = True
        vals, vecs = vals[keep], vecs[:, keep]
        vecs = vecs / np.sqrt(np.einsum("im,im->m", vecs, M @ vecs))
        big = np.argmax(np.abs(vecs), axis=0)
        vecs *= np.sign(vecs[big, np.arange(vecs.shape[1])])
        return Modes(np.sqrt(np.maximum(vals, 0)), vecs)

    t = {}
    t0 = time.perf_counter()
    mesh = make_mesh(cfg)
    model = PlateModel.build(mesh, cfg.make_laminate(), cfg.edges(list(mesh.boundaries or {})), cfg.footprints())
    t["assembly"] = time.perf_counter() - t0
    K, M = model.Kr.tocsc(), model.Mr.tocsc()
    cutoff, min_modes = cfg.cutoff_hz(), cfg.modes.min_modes
    t0 = time.perf_counter()
    modes = modes_lu(K, M, cutoff, min_modes)
    t["eigen"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = model.mount_dofs
    E = np.zeros((K.shape[0], len(b)))
    E[b, np.arange(len(b))] = 1.0
    X0 = spla.splu(K).solve(E)
    phi = modes.shapes[b]
    G0 = X0[b]
    Gres = G0 - (phi / modes.omega**2) @ phi.T
    Gres2 = X0.T @ (M @ X0) - (phi / modes.omega**4) @ phi.T
    H = modal_frf(2 * np.pi * cfg.frequency_hz(), modes.omega, phi, cfg.make_damping(), Gres, Gres2)
    t["frf"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    i = np.setdiff1d(np.arange(K.shape[0]), b)
    Kii, Kib, Mii, Mib = K[i][:, i], K[i][:, b].toarray(), M[i][:, i], M[i][:, b].toarray()
    Psi = -spla.splu(Kii.tocsc()).solve(Kib)
    Kbb = K[b][:, b].toarray() + Kib.T @ Psi
    Mbb = M[b][:, b].toarray() + Mib.T @ Psi + Psi.T @ Mib + Psi.T @ (Mii @ Psi)
    fixed = modes_lu(Kii, Mii, cutoff, min_modes)
    cb = CraigBampton(Kbb, Mbb, (Mib.T + Psi.T @ Mii) @ fixed.shapes, fixed.omega)
    t["craig_bampton"] = time.perf_counter() - t0
    return model, modes, H, cb, t


def one(name: str, method: str, out: str) -> dict:
    """Build one mesh with one method in this process; results pickled to ``out``."""
    from fem.config import PlateConfig

    mesh = MESHES[name] if MESHES[name] is not None else mixed_mesh_overrides()
    cfg = PlateConfig.load(overrides=mesh + ["output.vtu=false", "output.png=false"])
    if method == "baseline":
        model, modes, H, cb, t = baseline_build(cfg)
    else:
        os.environ["CMGPLATE_SOLVER"] = method
        from fem.build import build

        res = build(cfg)
        model, modes, H, cb, t = res.model, res.modes, res.H, res.craig_bampton, dict(res.timings)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    with open(out, "wb") as f:
        pickle.dump({"f": modes.frequency_hz, "H": H, "Kbb": cb.K_bb, "Mbb": cb.M_bb, "Mbq": np.abs(cb.M_bq),
                     "fq": cb.omega_q / (2 * np.pi)}, f)
    return {"name": name, "method": method, "dofs": int(model.Kr.shape[0]), "modes": len(modes),
            **{f"t_{k}": float(t.get(k, 0.0)) for k in STEPS}, "peak_MB": peak}


def differences(a: dict, b: dict) -> str:
    """Largest relative differences of the results of two runs."""
    out = []
    for key, label in (("f", "freq"), ("H", "FRF"), ("Kbb", "K_bb"), ("Mbb", "M_bb"), ("Mbq", "|M_bq|"), ("fq", "CB freq")):
        x, y = a[key], b[key]
        n = min(len(x), len(y))
        out.append(f"{label} {np.abs(x[:n] - y[:n]).max() / np.abs(y[:n]).max():.1e}")
    return ", ".join(out)


def direct_vs_modal(name: str) -> dict:
    from fem.build import build
    from fem.config import PlateConfig
    from fem.frf import direct_frf, modal_frf

    res = build(PlateConfig.load(overrides=MESHES[name]))
    m = res.model
    w = 2 * np.pi * res.frequency_hz
    t0 = time.perf_counter()
    Hd = direct_frf(m.Kr, m.Mr, m.mount_dofs, w, res.damping, res.modes, progress=True)
    t_direct = time.perf_counter() - t0
    t0 = time.perf_counter()
    Hm = modal_frf(w, res.modes.omega, res.modes.shapes[m.mount_dofs], res.damping, res.residual, res.residual2)
    t_modal = time.perf_counter() - t0
    diag_err = np.abs(np.einsum("fii->fi", Hm) / np.einsum("fii->fi", Hd) - 1).max()
    entry_err = (np.abs(Hm - Hd).max(axis=(1, 2)) / np.abs(Hd).max(axis=(1, 2))).max()
    t_all = t_modal + sum(res.timings[k] for k in ("factorization", "eigen", "frf"))
    return {"mesh": name, "dofs": int(m.Kr.shape[0]), "freqs": len(w), "t_direct": t_direct, "t_modal": t_modal,
            "t_modal_incl_eigen": t_all, "diag_err": float(diag_err), "entry_err": float(entry_err)}


def pyramid_child(out: str, repeat: int) -> dict:
    """Build the pyramid plate ``repeat`` times with the ``fem`` on ``sys.path``; results pickled to ``out``."""
    from fem.build import build
    from fem.config import PlateConfig

    cfg = PlateConfig.load(PYRAMID, ["output.vtu=false", "output.png=false"])
    runs = []
    for _ in range(repeat):
        c0, k0, w0 = time.process_time(), resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
        res = build(cfg)
        w1, k1 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        runs.append({"wall": w1 - w0, "cpu": time.process_time() - c0,
                     "child_cpu": (k1.ru_utime + k1.ru_stime) - (k0.ru_utime + k0.ru_stime),
                     "steps": dict(res.timings)})
    best = min(runs, key=lambda r: r["wall"])
    cb = res.craig_bampton
    with open(out, "wb") as f:
        pickle.dump({"f": res.modes.frequency_hz, "H": res.H, "Hp": res.response.H_pm,
                     "Hcb": cb.receptance(np.array([2 * np.pi * 300.0]))[0]}, f)
    return {"dofs": int(res.model.Kr.shape[0]), "modes": len(res.modes), "cb_modes": cb.n_modes, **best}


def pyramid(against: list[str], repeat: int) -> None:
    """The ``--pyramid`` row (module docstring)."""
    print(f"machine: {machine()}")
    env0 = dict(os.environ)
    rows, results = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"this tree": str(ROOT)}
        for rev in against:
            folder = Path(tmp) / rev
            folder.mkdir()
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "fem", "common"], capture_output=True,
                                     check=True).stdout
            subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
            trees[rev] = str(folder)
        for name, tree in trees.items():  # one round each, then a second: alternating, so a load change hits all
            out = os.path.join(tmp, f"{len(results)}.pkl")
            env = dict(env0, PYTHONPATH=tree)
            run = subprocess.run([sys.executable, __file__, "--pyramid-child", out, str(repeat)], capture_output=True,
                                 text=True, env=env, cwd=ROOT)
            if run.returncode:
                sys.exit(f"pyramid with {name} failed:\n{run.stderr[-2000:]}")
            rows[name] = json.loads(run.stdout.strip().splitlines()[-1])
            with open(out, "rb") as f:
                results[name] = pickle.load(f)
    print(f"\npyramid plate (4 mounts, 3 response points), best of {repeat} builds each:")
    print(f"{'code':<10s} {'DOFs':>7s} {'modes':>5s} {'CB q':>5s} {'wall s':>7s} {'CPU s':>6s} {'child CPU':>9s} "
          f"{'factor':>6s} {'eigen':>6s} {'FRF':>5s} {'CB':>5s}")
    for name, r in rows.items():
        st = r["steps"]
        print(f"{name:<10s} {r['dofs']:7d} {r['modes']:5d} {r['cb_modes']:5d} {r['wall']:7.2f} {r['cpu']:6.2f} "
              f"{r['child_cpu']:9.2f} {st.get('factorization', 0):6.2f} {st.get('eigen', 0):6.2f} "
              f"{st.get('frf', 0):5.2f} {st.get('craig_bampton_wait', st.get('craig_bampton', 0)):5.2f}")
    ref = rows["this tree"]
    for name, r in rows.items():
        if name != "this tree":
            print(f"  this tree / {name}: wall {ref['wall'] / r['wall']:.2f}, CPU {ref['cpu'] / r['cpu']:.2f}")
    print("(CB: the Craig-Bampton step in the build process (older code: the wait for its forked child); "
          "child CPU: the forked child's CPU seconds, beside the eigen solve)")
    print("largest relative differences against this tree:")
    for name, res in results.items():
        if name != "this tree":
            print(f"  {name}: " + ", ".join(
                f"{label} {np.abs(res[k] - results['this tree'][k]).max() / np.abs(results['this tree'][k]).max():.1e}"
                for k, label in (("H", "mount FRF"), ("Hp", "point FRF"), ("Hcb", "CB receptance at 300 Hz")))
                + f", f1 {res['f'][0]:.3f} vs {results['this tree']['f'][0]:.3f} Hz")
    print(f"{load()} at the end")


def pyramid_command(against: list[str], repeat: int, eigensolvers: list[str]) -> None:
    """The ``--pyramid-command`` rows (module docstring)."""
    import h5py

    print(f"machine: {machine()}")
    runs: dict[str, list[dict]] = {}
    digests: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"this tree": (str(ROOT), {})}
        for solver in eigensolvers:  # this tree with the eigen solver forced
            trees[f"this tree, {solver}"] = (str(ROOT), {"CMGPLATE_EIGENSOLVER": solver})
        for rev in against:
            folder = Path(tmp) / rev
            folder.mkdir()
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "fem", "common", "pipelines"],
                                     capture_output=True, check=True).stdout
            subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
            trees[rev] = (str(folder), {})
        for k in range(repeat):
            for name, (tree, env) in trees.items():  # alternating, so a load change hits every code
                out = Path(tmp) / f"out{k}-{len(runs.get(name, []))}-{abs(hash(name))}" / "pyramid4_plate.h5"
                k0, w0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
                run = subprocess.run([sys.executable, "-m", "pipelines.build_plate", "--config", str(PYRAMID),
                                      "--out", str(out), "--quiet"], capture_output=True, text=True, cwd=tree,
                                     env=dict(os.environ, PYTHONPATH=tree, MPLBACKEND="Agg", **env))
                w1, k1 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
                if run.returncode:
                    sys.exit(f"pyramid command with {name} failed:\n{run.stderr[-2000:]}")
                lines = run.stdout.splitlines()
                steps = next(line for line in lines if line.startswith("wall time [s]:"))
                cpu = next((line for line in lines if line.startswith("cpu time [s]:")), "cpu time [s]: -")
                runs.setdefault(name, []).append({"wall": w1 - w0, "load": load(), "steps": steps.split(": ", 1)[1],
                                                  "cpu_steps": cpu.split(": ", 1)[1],
                                                  "cpu": (k1.ru_utime + k1.ru_stime) - (k0.ru_utime + k0.ru_stime)})
                with h5py.File(out) as f:
                    digests[name] = str(f.attrs["content_sha256"])
                if k == 0:
                    shutil.copy(out, Path(tmp) / f"first-{abs(hash(name))}.h5")
        first = {name: Path(tmp) / f"first-{abs(hash(name))}.h5" for name in trees}
        print(f"\npyramid plate, the whole build_plate command (plate file, VTU, PNG), {repeat} runs each "
              "(wall and CPU of the process and its children; steps: the command's own wall and CPU times):")

        def walls(rs: list[dict]) -> str:
            return " ".join(f"{r['wall']:.2f}" for r in rs)

        for name, rs in runs.items():
            best = min(rs, key=lambda r: r["wall"])
            cpus = " ".join(f"{r['cpu']:.2f}" for r in rs)
            print(f"{name:<18s} wall {walls(rs)} s (best {best['wall']:.2f}), CPU {cpus} s")
            print(f"{'':<18s} steps of the best, wall: {best['steps']}")
            print(f"{'':<18s} CPU: {best['cpu_steps']}")
            print(f"{'':<18s} {', '.join(r['load'] for r in rs)}")
        for name in runs:
            if name != "this tree":
                ratio = min(r["wall"] for r in runs["this tree"]) / min(r["wall"] for r in runs[name])
                cpu = min(r["cpu"] for r in runs["this tree"]) / min(r["cpu"] for r in runs[name])
                same = digests[name] == digests["this tree"]
                print(f"  this tree / {name}: best wall {ratio:.2f}, best CPU {cpu:.2f}; plate file arrays "
                      + ("identical (content_sha256)" if same else
                         f"differ (content_sha256), largest relative difference per dataset: "
                         f"{largest_differences(first['this tree'], first[name])}"))


def largest_differences(a: Path, b: Path) -> str:
    """``dataset max|a - b| / max|a|`` for every float dataset of two plate files that differ."""
    import h5py

    out = []
    with h5py.File(a) as fa, h5py.File(b) as fb:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fc" and name in fb:
                x, y = obj[()], fb[name][()]
                if x.shape != y.shape:
                    out.append(f"{name} shape {x.shape} vs {y.shape}")
                elif np.any(x != y):
                    out.append(f"{name} {np.abs(x - y).max() / max(np.abs(x).max(), 1e-300):.1e}")
        fa.visititems(visit)
    return ", ".join(out) or "none"


def deflate_row() -> None:
    """``--deflate``: zlib level 1 against ISA-L level 1 on the pyramid plate file's large arrays (one thread)."""
    import zlib

    import h5py
    from isal import isal_zlib

    from common.h5layout import COMPRESS_ABOVE_BYTES

    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "pyramid4_plate.h5"
        subprocess.run([sys.executable, "-m", "pipelines.build_plate", "--config", str(PYRAMID), "--out", str(out),
                        "--quiet"], check=True, capture_output=True, cwd=ROOT, env=dict(os.environ, MPLBACKEND="Agg"))
        with h5py.File(out) as f:
            arrays = {}
            f.visititems(lambda n, o: arrays.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset)
                         and o.dtype.kind in "fci" and o.nbytes > COMPRESS_ABOVE_BYTES else None)
    print("\nshuffled 1 MiB chunks deflated at level 1, one thread:")
    total = {"zlib": [0.0, 0], "isal": [0.0, 0]}
    for name, a in sorted(arrays.items(), key=lambda kv: -kv[1].nbytes):
        raw = np.ascontiguousarray(a).view(np.uint8).reshape(-1, a.dtype.itemsize).T.tobytes()
        row = []
        for lib, fn in (("zlib", zlib.compress), ("isal", isal_zlib.compress)):
            t0 = time.perf_counter()
            size = sum(len(fn(raw[i:i + (1 << 20)], 1)) for i in range(0, len(raw), 1 << 20))
            dt = time.perf_counter() - t0
            total[lib][0] += dt
            total[lib][1] += size
            row.append(f"{lib} {dt:.3f} s {size / len(raw):.3f}")
        print(f"  {name:<28s} {a.nbytes / 1e6:6.1f} MB: " + ", ".join(row) + " (time, stored/raw)")
    print(f"  all: zlib {total['zlib'][0]:.2f} s {total['zlib'][1] / 1e6:.1f} MB, "
          f"isal {total['isal'][0]:.2f} s {total['isal'][1] / 1e6:.1f} MB; {load()}")


def sensor_row() -> None:
    """The ``--sensor`` comparison (module docstring)."""
    from fem.build import build
    from fem.config import PlateConfig

    point = {"name": "star_tracker", "position": [0.8, 0.3], "size": 0.08}
    out = {}
    for name, pts in (("no point", []), ("sensor", [point]), ("footprint", [{**point, "kind": "footprint"}])):
        out[name] = build(PlateConfig.from_dict({"response_points": pts, "output": {"vtu": False, "png": False}}))
    ref = out["no point"]
    print(f"default plate, {machine()}")
    for name, b in out.items():
        k = np.diag(np.linalg.inv(b.static_receptance))
        dH = np.abs(b.H - ref.H).max() / np.abs(ref.H).max()
        print(f"  {name:<10s} DOFs {b.model.Kr.shape[0]:6d}  f1 {b.modes.frequency_hz[0]:9.3f} Hz "
              f"({b.modes.frequency_hz[0] / ref.modes.frequency_hz[0] - 1:+.2e})  mount K_zz {k[2]:.4e} N/m "
              f"({k[2] / np.diag(np.linalg.inv(ref.static_receptance))[2] - 1:+.2e})  largest mount-FRF change {dH:.1e}")


def rank_row() -> None:
    """The ``--rank`` table (module docstring)."""
    from fem.build import make_mesh
    from fem.config import PlateConfig
    from fem.model import PlateModel
    from fem.solvers import SINGULAR_TOL, SingularStiffness, check_nonsingular, factor_stiffness

    def laminate(h):
        G = 70e9 / 2.66
        return {"preset": "custom", "shear_model": "correction_factor", "layers": [
            {"name": "al", "thickness": h, "E1": 70e9, "E2": 70e9, "G12": G, "G13": G, "G23": G, "nu12": 0.33,
             "rho": 2700.0, "angle_deg": 0.0}]}

    print(f"pivot test: Rayleigh quotient / max K_ii/M_ii (flagged singular below {SINGULAR_TOL:g})")
    for bnd, label in (({"default": "free"}, "free"), ({"default": "free", "edges": {"left": "simply_supported"}},
                       "one SS edge"), ({"default": "free", "edges": {"left": "clamped"}}, "cantilever")):
        for h in (0.001, 0.05):
            for size in (0.0625, 0.02):
                cfg = PlateConfig.from_dict({"laminate": laminate(h), "boundary": bnd, "mounts": [],
                                             "mesh": {"element_size": size, "edge_size": size}})
                mesh = make_mesh(cfg)
                m = PlateModel.build(mesh, cfg.make_laminate(), cfg.edges(list(mesh.boundaries)), [])
                d_k, d_m = m.Kr.diagonal(), m.Mr.diagonal()
                scale = np.max(np.abs(d_k[d_m > 0]) / d_m[d_m > 0])
                try:
                    F = factor_stiffness(m.Kr.tocsc(), "superlu")
                    v = np.sin(2.399963229728653 * np.arange(1, m.Kr.shape[0] + 1))
                    for _ in range(3):  # the inverse iteration of check_nonsingular
                        v = F.solve(m.Mr @ v)
                        v /= np.linalg.norm(v)
                    ratio = float(v @ (m.Kr @ v)) / float(v @ (m.Mr @ v)) / scale
                    try:
                        check_nonsingular(F.solve, m.Kr, m.Mr)
                        verdict = "nonsingular"
                    except SingularStiffness:
                        verdict = "singular"
                    print(f"  {label:<12s} h {1e3 * h:4.0f} mm, mesh {size:6.4f} m: {ratio: .2e}  {verdict}")
                except SingularStiffness as exc:
                    print(f"  {label:<12s} h {1e3 * h:4.0f} mm, mesh {size:6.4f} m: factorization failed ({exc})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--meshes", default="coarse,default,mixed,free,fine", help="comma-separated subset of " + ",".join(MESHES))
    p.add_argument("--direct-mesh", choices=[k for k, v in MESHES.items() if v is not None], help="also compare with the direct harmonic solve on this mesh")
    p.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    p.add_argument("--pyramid", action="store_true", help="the pyramid plate against --against revisions (docstring)")
    p.add_argument("--against", default=AGAINST, help=f"comma-separated git revisions for --pyramid (default {AGAINST})")
    p.add_argument("--repeat", type=int, default=2, help="builds per code for --pyramid (best wall time)")
    p.add_argument("--pyramid-child", nargs=2, help=argparse.SUPPRESS)
    p.add_argument("--pyramid-command", action="store_true",
                   help="the whole build_plate command on the pyramid plate against --against revisions (docstring)")
    p.add_argument("--eigensolvers", default="",
                   help="--pyramid-command: also this tree with CMGPLATE_EIGENSOLVER forced to each (e.g. arpack)")
    p.add_argument("--deflate", action="store_true", help="zlib vs ISA-L level 1 on the pyramid plate file's arrays")
    p.add_argument("--sensor", action="store_true", help="sensor vs footprint response point on the default plate")
    p.add_argument("--rank", action="store_true", help="the pivot test on singular and valid thin plates")
    args = p.parse_args()
    if args.deflate:
        deflate_row()
        return
    if args.sensor:
        sensor_row()
        return
    if args.rank:
        rank_row()
        return
    if args.child:
        print(json.dumps(one(*args.child)))
        return
    if args.pyramid_child:
        print(json.dumps(pyramid_child(args.pyramid_child[0], int(args.pyramid_child[1]))))
        return
    if args.pyramid_command:
        pyramid_command([r for r in args.against.split(",") if r], max(1, args.repeat),
                        [e for e in args.eigensolvers.split(",") if e])
        return
    if args.pyramid:
        pyramid([r for r in args.against.split(",") if r], max(1, args.repeat))
        return
    from fem.solvers import available_backends

    print(f"machine: {machine()}")
    meshes = [m for m in args.meshes.split(",") if m]
    bad = [m for m in meshes if m not in MESHES]
    if bad:
        p.error(f"--meshes: unknown {bad}; choose from {list(MESHES)}")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    rows, results = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in meshes:
            methods = available_backends() + (["baseline"] if name in BASELINE_MESHES else [])
            for method in methods:
                out = os.path.join(tmp, f"{name}-{method}.pkl")
                run = subprocess.run([sys.executable, __file__, "--child", name, method, out], capture_output=True,
                                     text=True, env=env, cwd=ROOT)
                if run.returncode:
                    sys.exit(f"{name}/{method} failed:\n{run.stderr[-2000:]}")
                rows.append(json.loads(run.stdout.strip().splitlines()[-1]))
                with open(out, "rb") as f:
                    results[name, method] = pickle.load(f)
    print(f"\n{'mesh':<8s} {'method':<9s} {'DOFs':>7s} {'modes':>5s} {'assembly':>9s} {'factor':>7s} {'eigen':>7s} "
          f"{'FRF':>6s} {'CB':>6s} {'solve':>7s} {'speed-up':>8s} {'peak MB':>8s}")

    def solve_wall(r: dict) -> float:  # ours: the static child's time counts only as the wait for it (inside FRF)
        return r["t_factorization"] + r["t_eigen"] + r["t_frf"] + r["t_craig_bampton"]

    for r in rows:
        solve = solve_wall(r)
        base = next((b for b in rows if b["name"] == r["name"] and b["method"] == "baseline"), None)
        ratio = f"{solve_wall(base) / solve:7.1f}x" if base else "       -"
        print(f"{r['name']:<8s} {r['method']:<9s} {r['dofs']:7d} {r['modes']:5d} {r['t_assembly']:9.2f} "
              f"{r['t_factorization']:7.2f} {r['t_eigen']:7.2f} {r['t_frf']:6.2f} {r['t_craig_bampton']:6.2f} "
              f"{solve:7.2f} {ratio} {r['peak_MB']:8.0f}")
    print("(wall seconds; solve = factor + eigen + FRF + CB (ours: the static solutions run in a forked child beside"
          " the eigen solve, FRF holds the wait for them; CB is the Ritz reduction on the retained modes and static"
          " solutions), speed-up of solve against the baseline on the same mesh; baseline: no separate factor"
          " column, its factorizations are inside eigen/FRF/CB)")
    print(f"{load()} at the end")
    print("\nlargest relative differences between the methods (same mesh):")
    for name in meshes:
        ref = "baseline" if (name, "baseline") in results else "superlu"
        for (n2, method), res in results.items():
            if n2 == name and method != ref:
                print(f"  {name}: {method} vs {ref}: {differences(res, results[name, ref])}")
    if args.direct_mesh:
        d = direct_vs_modal(args.direct_mesh)
        print(f"\nFRF on the full grid, {d['mesh']} mesh ({d['dofs']} DOFs), {d['freqs']} frequencies, 6x6 mount receptance:")
        print(f"  direct harmonic solve (baseline)   {d['t_direct']:9.2f} s")
        print(f"  modal + residual synthesis         {d['t_modal']:9.4f} s   ratio {d['t_direct'] / d['t_modal']:9.0f}x")
        print(f"  modal incl. eigen + static solves  {d['t_modal_incl_eigen']:9.2f} s   "
              f"ratio {d['t_direct'] / d['t_modal_incl_eigen']:9.1f}x")
        print(f"  max error: diagonal {d['diag_err']:.2e} (relative), any entry {d['entry_err']:.2e} (relative to |H|max)")


if __name__ == "__main__":
    main()

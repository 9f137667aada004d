"""One plotting style for every figure of the project (physics-free).

- Fixed layouts: margins in inches, no constrained or tight layout (their
  tight-bbox passes were most of the figure time), titles at a fixed height.
- Log axes with one labelled tick per decade (at most ``LOG_TICKS``), no
  minor ticks, plain ``1e-3`` labels (no mathtext).
- Lines with more points than the panel has pixels are drawn as their
  min/max envelope per pixel column (`envelope`): peaks and notches stay.
- A curve whose largest magnitude is below `ZERO_REL` (1e-9) of the largest in
  its figure is not drawn; its panel says "zero by symmetry" instead of
  auto-scaling round-off onto the axis (`zero_by_symmetry`).
- Mode shapes: a diverging colour map centred on zero (`diverging_norm`) with
  a colour bar.
- Axis labels at fixed distances from their panel (no search of the tick
  label boxes at each draw).
- Ticks drawn as plain artists (`static_ticks`: one LineCollection of grid
  lines and tick marks per panel, a Text per label, at the positions and
  with the labels of the axis' own locator and formatter) instead of
  matplotlib's per-tick objects.
- `save` draws with Agg and writes the PNG atomically (`png_bytes`: RGB,
  unfiltered rows, zlib) and closes the figure, or, for ``panels(...,
  reuse=True)``, keeps it for the next figure of the same layout in this
  process (blanked then: no new Axes); `FigureWriter` runs figure jobs in
  worker processes that import matplotlib once.

matplotlib is imported lazily (`pyplot`), with the Agg backend.
"""

from __future__ import annotations

import os
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .files import atomic_write
from .timeline import mark

ZERO_REL = 1e-9
"""Curves below this fraction of the largest magnitude in a figure are drawn as zero by symmetry."""
ZERO_TEXT = "zero by symmetry\n(< 1e-9 of the largest in this figure)"
DPI = 110
PNG_COMPRESSION = 3  # zlib level of `png_bytes`: as fast as 1 on these rows, files 5 % smaller; 4-6 cost 1.5-2x
X_TICKS = 6
LABEL_GAP = (0.27, 0.5)
"""Distance (inches) of the x label below and the y label left of a panel (outside the tick labels)."""
LOG_TICKS = 6
COLORS = ("C0", "C3", "C2", "C1", "C4", "C5")
RC = {
    "axes.titley": 1.0,  # a fixed title height: no per-draw tight-bbox search
    "axes.titlepad": 4.0,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.0,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "axes.formatter.use_mathtext": False,
    "text.hinting": "none",  # glyphs unhinted: text is most of the drawing time, about 25 % less of it
}


def pyplot():
    """matplotlib.pyplot on the Agg backend, with the project style applied."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(RC)
    return plt


_SPARE: dict[tuple, tuple] = {}
"""Figures kept by `save` for the next `panels(..., reuse=True)` of the same layout in this process (blanked then)."""
_REUSABLE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Figures of ``panels(..., reuse=True)`` not yet saved -> (layout key, axes, suptitle Text or None)."""


def panels(nrows: int, ncols: int, panel_size: tuple[float, float] = (4.0, 2.6), *, sharex: bool = False,
           title: str | None = None, left: float = 0.75, right: float = 0.2, bottom: float = 0.55,
           top: float = 0.45, wspace: float = 0.65, hspace: float = 0.55, reuse: bool = False):
    """A figure of ``nrows x ncols`` panels with fixed margins and gaps (inches). Returns (fig, axes [nrows, ncols]).

    ``reuse=True``: `save` keeps the figure instead of closing it and the
    next ``panels`` call of the same layout in this process gets it back,
    blanked (creating the Axes was a quarter of a couple figure's CPU).
    Only for figures built from lines, collections, texts, patches, titles,
    axis labels, scales, limits and legends (what is removed or reset then).
    """
    key = (nrows, ncols, tuple(panel_size), sharex, bool(title), left, right, bottom, top, wspace, hspace)
    plt = pyplot()
    if reuse and key in _SPARE:
        fig, axes, heading = _SPARE.pop(key)
        if _blank(fig, axes, heading):
            if heading is not None:
                heading.set_text(title)
            _REUSABLE[fig] = (key, axes, heading)
            return fig, axes
        plt.close(fig)
    pw, ph = panel_size
    width = left + right + ncols * pw + (ncols - 1) * wspace
    height = bottom + top + nrows * ph + (nrows - 1) * hspace + (0.3 if title else 0.0)
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), sharex=sharex, squeeze=False)
    for ax in axes.flat:
        _panel_axes(ax, pw, ph)
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - (top + (0.3 if title else 0.0)) / height,
                        wspace=wspace / pw, hspace=hspace / ph)
    heading = fig.suptitle(title, y=1 - 0.12 / height, va="top", fontsize=10) if title else None
    if reuse:
        _REUSABLE[fig] = (key, axes, heading)
    return fig, axes


def close_spare_figures() -> None:
    """Close the figures that `save` kept for reuse in this process."""
    import matplotlib.pyplot as plt

    while _SPARE:
        plt.close(_SPARE.popitem()[1][0])


def _panel_axes(ax, pw: float, ph: float) -> None:
    """A panel's locators (about `X_TICKS` ticks) and axis-label positions (``pw x ph`` inches panel)."""
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(X_TICKS))
    ax.yaxis.set_major_locator(MaxNLocator(X_TICKS))
    # axis labels at fixed distances: no search of every panel's tick-label boxes at each draw
    ax.xaxis.set_label_coords(0.5, -LABEL_GAP[0] / ph)
    ax.yaxis.set_label_coords(-LABEL_GAP[1] / pw, 0.5)


def _blank(fig, axes, heading) -> bool:
    """Remove what was drawn on a `panels` figure and reset its panels; False when it has other axes (colour bars)."""
    if fig.axes != list(axes.flat):
        return False
    fw, fh = fig.get_size_inches()
    rescaled: set = set()
    for ax in axes.flat:
        for artist in [*ax.lines, *ax.collections, *ax.texts, *ax.patches, *ax.images, *ax.artists, *ax.tables]:
            artist.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        for loc in ("center", "left", "right"):
            if ax.get_title(loc):
                ax.set_title("", loc=loc)
        if ax.get_xlabel():
            ax.set_xlabel("")
        if ax.get_ylabel():
            ax.set_ylabel("")
        for name, shared in (("x", ax.get_shared_x_axes()), ("y", ax.get_shared_y_axes())):
            if (ax, name) not in rescaled:  # a scale set on one of shared axes is set on all of them
                getattr(ax, f"set_{name}scale")("linear")  # also the default locators and formatters
                rescaled.update((a, name) for a in shared.get_siblings(ax))
        ax.relim()
        ax.set_autoscale_on(True)
        pos = ax.get_position()
        _panel_axes(ax, pos.width * fw, pos.height * fh)
    for artist in [*fig.texts, *fig.legends, *fig.lines, *fig.patches, *fig.images, *fig.artists]:
        if artist is not heading:
            artist.remove()
    return True


def _decade_label(v: float, _pos=None) -> str:
    if v <= 0:
        return ""
    e = np.log10(v)
    return f"1e{int(round(e))}" if abs(e - round(e)) < 1e-6 else ""


def log_axis(ax, axis: str = "y") -> None:
    """Log scale on ``axis`` ('x' or 'y'): decades only, no minor ticks, plain labels."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    getattr(ax, f"set_{axis}scale")("log")
    a = ax.yaxis if axis == "y" else ax.xaxis
    a.set_major_locator(LogLocator(base=10.0, numticks=LOG_TICKS))
    a.set_minor_locator(NullLocator())
    a.set_major_formatter(FuncFormatter(_decade_label))


def _tick_layout(axis, lo: float, hi: float) -> tuple[np.ndarray, list[str]]:
    """Positions (axes fractions) and labels of the major ticks that ``axis`` would draw on ``[lo, hi]``.

    The axis' own locator and formatter (public API), filtered to the view
    interval as matplotlib does (within 1e-10 of its width, in scale space).
    """
    locs = np.asarray(axis.get_major_locator()(), dtype=float)
    scale = axis.get_transform()
    a, b = scale.transform(np.array([lo, hi], dtype=float))
    frac = (scale.transform(locs) - a) / (b - a) if locs.size else locs
    keep = np.abs(frac - np.clip(frac, 0.0, 1.0)) <= 1e-10
    locs, frac = locs[keep], frac[keep]
    return frac, (axis.get_major_formatter().format_ticks(locs) if locs.size else [])


def static_ticks(fig, axes) -> None:
    """Draw the major ticks, grid lines and tick labels of ``axes`` as plain artists, then switch matplotlib's off.

    Why: matplotlib builds a ``Tick`` (three Line2D and two Text artists) for
    every tick at every draw, hidden labels included; in the couple figures
    that was over half of the drawing time. Here each panel gets ONE
    LineCollection (grid lines and tick marks, the rc style) and a Text per
    visible label, at the positions and with the labels of the axis' own
    locator and formatter (the same as matplotlib would draw: log decades,
    ``MaxNLocator``, fixed ticks); then both locators become NullLocator.
    Offset texts (``1e-5`` above the y axis) stay matplotlib's.

    Call it last, when the limits are final (they are not followed
    afterwards). Honours hidden tick labels (``labelbottom``/``labelleft``,
    e.g. inner panels of ``sharex``); ticks on the bottom and left only.
    """
    import matplotlib as mpl
    from matplotlib.collections import LineCollection
    from matplotlib.ticker import NullLocator
    from matplotlib.transforms import ScaledTranslation

    rc = mpl.rcParams
    fw, fh = fig.get_size_inches()
    grid = mpl.colors.to_rgba(rc["grid.color"], rc["grid.alpha"])
    plans = []
    for ax in axes:  # every layout first: shared axes share one locator, nulled afterwards
        pos = ax.get_position()
        x_lim, y_lim = ax.get_xlim(), ax.get_ylim()
        plans.append((ax, pos.width * fw, pos.height * fh,
                      _tick_layout(ax.xaxis, *x_lim), _tick_layout(ax.yaxis, *y_lim)))
    for ax, width_in, height_in, (fx, x_labels), (fy, y_labels) in plans:
        segments, colors, widths = [], [], []
        for name, frac, labels, size_in in (("x", fx, x_labels, height_in), ("y", fy, y_labels, width_in)):
            kw = getattr(ax, f"{name}axis").get_tick_params()
            grid_on = kw.get("gridOn", rc["axes.grid"] and rc["axes.grid.which"] in ("both", "major"))
            tick = rc[f"{name}tick.major.size"] / 72 / size_in  # tick length as an axes fraction, outward
            ends = np.stack([frac, frac], axis=1)
            across = [([0.0, 1.0], grid_on, grid, rc["grid.linewidth"]),
                      ([0.0, -tick], kw.get("left" if name == "y" else "bottom", True), rc[f"{name}tick.color"],
                       rc[f"{name}tick.major.width"])]
            for span, on, color, lw in across:
                if on and frac.size:
                    other = np.broadcast_to(np.asarray(span), ends.shape)
                    segments.append(np.stack([ends, other] if name == "x" else [other, ends], axis=2))
                    colors += [color] * frac.size
                    widths += [lw] * frac.size
            if not kw.get("labelleft" if name == "y" else "labelbottom", True):
                continue
            pad = (rc[f"{name}tick.major.size"] + rc[f"{name}tick.major.pad"]) / 72  # inches, as matplotlib
            color = rc[f"{name}tick.labelcolor"]
            color = rc[f"{name}tick.color"] if color == "inherit" else color
            if name == "x":
                tr = ax.transAxes + ScaledTranslation(0, -pad, fig.dpi_scale_trans)
                for f, s in zip(frac, labels):
                    fig.text(f, 0.0, s, transform=tr, ha="center", va="top", fontsize=rc["xtick.labelsize"],
                             color=color)
            else:
                tr = ax.transAxes + ScaledTranslation(-pad, 0, fig.dpi_scale_trans)
                for f, s in zip(frac, labels):
                    fig.text(0.0, f, s, transform=tr, ha="right", va="center_baseline",
                             fontsize=rc["ytick.labelsize"], color=color)
        if segments:
            lines = LineCollection(np.concatenate(segments), colors=colors, linewidths=widths,
                                   transform=ax.transAxes, clip_on=False, zorder=1.5)
            ax.add_collection(lines, autolim=False)
    for ax, *_ in plans:
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(NullLocator())
            axis.set_minor_locator(NullLocator())


def envelope(x: np.ndarray, y: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Min/max envelope of ``y(x)`` in ``columns`` equal index bins, both in index order.

    Returns the curve unchanged when it has at most ``2 columns`` points. NaNs
    are ignored within a bin (a bin of NaNs stays NaN).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = y.size
    if n <= 2 * columns:
        return x, y
    edges = np.linspace(0, n, columns + 1).astype(int)
    width = int(np.diff(edges).max())
    idx = np.minimum(edges[:-1, None] + np.arange(width)[None, :], edges[1:, None] - 1)  # [columns, width]
    yb = y[idx]
    filled = np.where(np.isnan(yb), np.inf, yb)
    i_min = np.take_along_axis(idx, np.argmin(filled, axis=1)[:, None], 1)[:, 0]
    filled = np.where(np.isnan(yb), -np.inf, yb)
    i_max = np.take_along_axis(idx, np.argmax(filled, axis=1)[:, None], 1)[:, 0]
    pair = np.sort(np.stack([i_min, i_max], axis=1), axis=1).ravel()
    return x[pair], y[pair]


def zero_by_symmetry(peaks: Sequence[float] | np.ndarray, rel: float = ZERO_REL) -> np.ndarray:
    """Which curves are zero by symmetry: largest magnitude <= ``rel`` x the largest of all ``peaks``.

    ``peaks`` holds each curve's largest magnitude (one figure's curves). When
    every peak is 0 they are all zero.
    """
    p = np.abs(np.asarray(peaks, dtype=float))
    top = p.max() if p.size else 0.0
    return p <= rel * top if top > 0 else np.ones(p.shape, dtype=bool)


def mark_zero(ax, names: Sequence[str] = ()) -> None:
    """Write "zero by symmetry" on a panel (naming the curves if some others are drawn)."""
    if not names:
        ax.text(0.5, 0.5, ZERO_TEXT, transform=ax.transAxes, ha="center", va="center", fontsize=8, color="0.35")
    else:
        ax.text(0.98, 0.03, ", ".join(names) + ": zero by symmetry", transform=ax.transAxes, ha="right",
                va="bottom", fontsize=7, color="0.35", bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})


def log_magnitude_panel(ax, x: np.ndarray, curves: dict[str, np.ndarray], zero: dict[str, bool], span: float,
                        columns: int = 400, styles: Sequence[str] = ("-", "--", ":")) -> None:
    """|curve| on a log y axis; zero-by-symmetry curves are named instead of drawn; ``span`` decades shown.

    ``curves`` name -> complex or real [N] (same x); ``zero`` name -> bool
    (from `zero_by_symmetry` over the whole figure).
    """
    log_axis(ax, "y")
    drawn = [n for n in curves if not zero[n]]
    top = 0.0
    for k, (name, c) in enumerate(curves.items()):
        if zero[name]:
            continue
        y = np.abs(np.asarray(c)).astype(float)
        top = max(top, float(np.nanmax(y)))
        y[y <= 0] = np.nan
        ax.plot(*envelope(x, y, columns), styles[k % len(styles)], color=COLORS[k % len(COLORS)], label=name)
    zeros = [n for n in curves if zero[n]]
    if zeros:
        mark_zero(ax, zeros if drawn else ())
    if top > 0:
        ax.set_ylim(top * 10.0 ** (-span), top * 3)
    else:
        from matplotlib.ticker import NullLocator

        ax.yaxis.set_major_locator(NullLocator())  # no y ticks (set_yticks would build Tick objects)
    lim = (float(x[0]), float(x[-1]))
    if ax.get_autoscalex_on() or ax.get_xlim() != lim:  # once for shared x axes (each call sets all of them)
        ax.set_xlim(*lim)


def diverging_norm(values: np.ndarray):
    """A colour normalization centred on zero: symmetric limits +-max|values|."""
    from matplotlib.colors import Normalize

    m = float(np.abs(values).max()) or 1.0
    return Normalize(vmin=-m, vmax=m)


def png_bytes(rgba: np.ndarray, dpi: float, software: str = "") -> bytes:
    """A PNG file of an 8-bit image ``rgba`` [height, width, 4]: RGB when it is opaque, else RGBA.

    Rows unfiltered (PNG filter type 0) and zlib level `PNG_COMPRESSION`:
    on these figures (white background, thin lines) that is 3x less CPU
    than PIL's encoder (which tries every filter on every row, on RGBA),
    for files of the same size. ``dpi`` goes into the pHYs chunk,
    ``software`` into a tEXt chunk.
    """
    import struct
    import zlib

    rgba = np.asarray(rgba, dtype=np.uint8)
    if rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"rgba: expected an array [height, width, 4] of uint8, got shape {rgba.shape}")
    h, w = rgba.shape[:2]
    opaque = bool((rgba[:, :, 3] == 255).all())
    channels = 3 if opaque else 4
    rows = np.empty((h, 1 + w * channels), dtype=np.uint8)
    rows[:, 0] = 0  # each row's filter type: None
    pixels = rows[:, 1:].reshape(h, w, channels)
    for c in range(channels):  # one channel at a time: 5x faster than copying rgba[:, :, :3] at once
        pixels[:, :, c] = rgba[:, :, c]

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ppm = int(round(dpi / 0.0254))  # pixels per metre
    return b"".join([
        b"\x89PNG\r\n\x1a\n",
        chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2 if opaque else 6, 0, 0, 0)),
        chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)),
        chunk(b"tEXt", b"Software\0" + software.encode("latin-1", "replace")) if software else b"",
        chunk(b"IDAT", zlib.compress(rows, PNG_COMPRESSION)),
        chunk(b"IEND", b""),
    ])


def save(fig, path: str | Path, dpi: int = DPI) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (`png_bytes`: drawn by Agg, encoded here) and close it."""
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    spare = _REUSABLE.pop(fig, None)
    try:
        if fig.dpi != dpi:
            fig.set_dpi(dpi)
        canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
        canvas.draw()
        data = png_bytes(np.asarray(canvas.buffer_rgba()), dpi,
                         f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
        return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))
    finally:
        if spare is not None and fig.dpi == DPI:  # blanked when the next figure of its layout asks for it
            old = _SPARE.pop(spare[0], None)
            if old is not None:
                plt.close(old[0])
            _SPARE[spare[0]] = (fig, spare[1], spare[2])
        else:
            plt.close(fig)


FigureJob = tuple[Callable[..., Path], tuple, dict]
"""(function, args, kwargs): a module-level function that draws and saves one figure, returning its path."""


def _worker_init() -> None:
    """Figure workers leave SIGINT/SIGTERM to the parent (which stops them), die with it, import matplotlib and
    run without the cyclic garbage collector.

    The five couple figures leave about 1 400 objects of cyclic garbage (no
    measurable memory), while the collector's passes over the live figures
    took 20-140 ms of their 1.4 s of CPU (a full pass about 0.1 s).
    """
    import gc
    import signal

    from .background import _die_with_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    gc.disable()  # inherited by the workers forked from this one
    pyplot()
    mark("figures: matplotlib imported")


def _serve(tasks, results, cancelled) -> None:
    """Run jobs ``(index, func, args, kwargs)`` from ``tasks`` until the sentinel None; results go to ``results``."""
    while (job := tasks.get()) is not None:
        i, func, args, kwargs = job
        if cancelled.is_set():
            continue
        name = Path(args[0]).name if args and isinstance(args[0], (str, Path)) else f"job {i}"
        mark(f"figures: {name} started")
        try:
            results.put((i, True, func(*args, **kwargs)))
            mark(f"figures: {name} written")
        except BaseException as exc:  # re-raised by the parent
            try:
                results.put((i, False, exc))
            except Exception:  # noqa: BLE001 - the exception does not pickle
                results.put((i, False, RuntimeError(f"figure job {i} failed: {exc!r}")))


def _leader(n: int, tasks, results, cancelled) -> None:
    """The first worker: imports matplotlib, forks the other ``n - 1`` from itself, serves, reports dead workers."""
    _worker_init()
    pids = []
    for _ in range(n - 1):
        pid = os.fork()
        if pid == 0:  # another worker, with matplotlib already imported
            code = 1
            try:
                from .background import _die_with_parent

                _die_with_parent()  # not inherited through fork
                _serve(tasks, results, cancelled)
                results.close()
                results.join_thread()  # flush before os._exit
                code = 0
            finally:
                os._exit(code)
        pids.append(pid)
    _serve(tasks, results, cancelled)
    for pid in pids:
        code = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
        if code:
            results.put((-1, False, RuntimeError(f"a figure worker died (exit code {code}; out of memory?)")))


class FigureWriter:
    """Figures rendered by worker processes while the caller writes other files.

    Start it early, `submit` figure jobs, then `wait` for their paths. With
    ``workers > 1`` one process is forked that imports matplotlib (about half
    a second of CPU) and then forks the other workers from itself, so
    matplotlib is imported once and every worker starts with it loaded; jobs
    (pickled: module-level functions, small arguments) go to whichever worker
    is free, in submission order. ``workers <= 1`` (or no fork here, or
    ``CMGPLATE_SERIAL=1``) draws in this process at `wait`.
    """

    def __init__(self, workers: int | None = None):
        n = workers if workers is not None else min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                                                   else (os.cpu_count() or 1))
        from .background import fork_available

        self.workers = max(1, n) if fork_available() else 1  # CMGPLATE_SERIAL=1: everything in this process
        self._jobs: list[FigureJob] = []
        self._leader = None
        self._stopped = False
        if self.workers > 1:
            import multiprocessing as mp

            ctx = mp.get_context("fork")
            # a Queue (not a SimpleQueue): its feeder thread writes the pickled jobs to the pipe, so `submit`
            # returns at once instead of blocking while the workers are busy and the pipe buffer is full
            self._tasks, self._results, self._cancelled = ctx.Queue(), ctx.Queue(), ctx.Event()
            self._leader = ctx.Process(target=_leader, args=(self.workers, self._tasks, self._results, self._cancelled),
                                       daemon=True)
            self._leader.start()

    def submit(self, func: Callable[..., Path], *args: Any, **kwargs: Any) -> None:
        if self._leader is not None:
            self._tasks.put((len(self._jobs), func, args, kwargs))
        self._jobs.append((func, args, kwargs))

    def wait(self) -> list[Path]:
        """Paths of the written figures, in submission order (re-raises the first failure)."""
        if self._leader is None:
            return [f(*a, **k) for f, a, k in self._jobs]
        import queue

        self._stop()
        out: dict[int, Any] = {}
        try:
            while len(out) < len(self._jobs):
                try:
                    i, ok, value = self._results.get(timeout=0.5)
                except queue.Empty:
                    if not self._leader.is_alive():
                        raise RuntimeError(f"the figure workers stopped with {len(self._jobs) - len(out)} "
                                           f"figure(s) unwritten (exit code {self._leader.exitcode})") from None
                    continue
                if not ok:
                    raise value
                out[i] = value
            return [out[i] for i in range(len(self._jobs))]
        finally:
            self.close()

    def _stop(self) -> None:
        """No more jobs: one sentinel per worker."""
        if not self._stopped:
            for _ in range(self.workers):
                self._tasks.put(None)
            self._stopped = True

    def close(self) -> None:
        """Stop the workers: jobs not started are dropped, running ones finish."""
        if self._leader is None:
            return
        self._cancelled.set()
        self._stop()
        self._leader.join(timeout=30)
        if self._leader.is_alive():  # pragma: no cover - a job that hangs
            self._leader.terminate()
            self._leader.join()
        self._results.close()
        self._leader = None

"""``python -m pipelines.study STUDY.toml``: run a design or uncertainty study on Dask.

Writes the study folder (default ``out/study_<name>``): ``study.h5`` (case
table and outputs), the per-case journal, and the report (statistics CSV,
sensitivity / map / curve figures). See docs/study.md.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from common.cli import close_progress_bars, print_error
from common.resources import memory_error_message

from .spec import StudyError, load_spec


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m pipelines.study", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", type=Path, help="study file (TOML), e.g. studies/mount_stiffness.toml")
    p.add_argument("--out", type=Path, help="study folder (default out/study_<name>)")
    p.add_argument("--cache", type=Path, default=Path("out/plate_cache"),
                   help="plate-file cache shared by studies (default out/plate_cache)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 "
                                       "(default: a local cluster on this machine)")
    p.add_argument("--workers", type=int, help="local cluster: number of worker processes (default: one per core); "
                                               "0: no Dask, the cases run in this process plate by plate (the "
                                               "quickest for short studies on a small machine)")
    p.add_argument("--memory-limit", default="auto", help="local cluster: memory limit per worker, e.g. 4GiB (default auto)")
    p.add_argument("--resume", action="store_true", help="continue a study from its journal (finished cases are kept)")
    p.add_argument("--yes", action="store_true", help="run a study larger than study.max_cases")
    p.add_argument("--no-report", action="store_true", help="skip the statistics and figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        spec = load_spec(args.study)
        out = args.out or Path("out") / f"study_{spec.name}"
        from .runner import run_study

        run = run_study(spec, out, cache=args.cache, scheduler=args.scheduler, workers=args.workers,
                        memory_limit=args.memory_limit, resume=args.resume, yes=args.yes, progress=not args.quiet)
        written = []
        if not args.no_report:
            from .report import write_report

            written = write_report(run.store_path)
    except StudyError as exc:
        print_error(str(exc))
        return 2
    except MemoryError:
        print_error(memory_error_message())
        return 2
    except KeyboardInterrupt:
        close_progress_bars()
        print("study interrupted: finished cases are kept in the journal; continue with --resume", file=sys.stderr)
        return 130
    print(f"study '{spec.name}': {run.n_cases} cases, {run.n_done} done, {run.n_failed} failed"
          + (f", {run.n_skipped} finished earlier" if run.n_skipped else "")
          + f"; {run.n_plates_built} plate build(s); {run.wall_time_s:.1f} s")
    summary = run.store_path.parent / "isolation_summary.txt"
    if summary in written:
        print(summary.read_text().rstrip())
    print(f"written: {run.store_path}" + "".join(f", {w}" for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``harness report SWEEP | RUN_DIR...``: the PDF report of a sweep or of run directories, from
their results files alone.

What the report contains and how its numbers are computed: ``docs/reports.md``. Nothing here
imports torch; matplotlib and pandas are imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.core.errors import HarnessError
from harness.core.files import check_creatable

MAX_REPS = 100_000
"""the most bootstrap resamples (each is one pass over every run's scores)"""

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("sweep", nargs="+", metavar="SWEEP_OR_RUN_DIR",
                        help="sweep name (a directory under --storage) or a path to a sweep directory; or one "
                             "or more run directories (harness run --out)")
    parser.add_argument("--storage", type=Path, default=Path("results"),
                        help="where sweeps live (default: results)")
    parser.add_argument("--out", type=Path,
                        help="PDF to write (default: SWEEP_DIR/report.pdf, RUN_DIR/report.pdf for one run, "
                             "report.pdf in the runs' common folder for several); its figures and tables go "
                             "into the folder of the same name without .pdf")
    parser.add_argument("--reps", type=int, default=None, help="bootstrap resamples (default 2000)")


def main(args: argparse.Namespace) -> int:
    import matplotlib

    from reports import stats
    from reports.load import load_sweep, resolve_sweep
    from reports.pdf import REPORT_PDF, build_report
    from reports.runs import is_run_dir, load_runs

    if args.reps is not None and not 1 <= args.reps <= MAX_REPS:
        raise HarnessError(f"--reps must be in [1, {MAX_REPS}], got {args.reps}")
    if args.out is not None:
        check_creatable(args.out, "--out")
    if all(is_run_dir(Path(p)) for p in args.sweep):
        results = load_runs(args.sweep)
    elif len(args.sweep) == 1:
        results = load_sweep(resolve_sweep(args.sweep[0], args.storage))
    else:
        not_runs = [p for p in args.sweep if not is_run_dir(Path(p))]
        raise HarnessError(f"{not_runs[0]} is not a run directory (no config.yaml): report one sweep, or "
                           "one or more run directories")
    reps = args.reps if args.reps is not None else stats.REPS
    # Names of runs and sweeps are the user's text: a `$` in one is not the start of a formula
    with matplotlib.rc_context({"text.parse_math": False}):
        report = build_report(results, args.out or results.path / REPORT_PDF, reps=reps)
    not_finished = int((results.trials["status"] != "finished").sum())
    print(f"report: {report.pdf} ({len(report.pages)} pages: {', '.join(report.pages)})")
    print(f"figures and tables: {report.folder}/ ({len(report.files) - 1} files)")
    if not_finished:
        print(f"note: {not_finished} of {len(results.trials)} trials not finished; marked in the report",
              file=sys.stderr)
    return 0

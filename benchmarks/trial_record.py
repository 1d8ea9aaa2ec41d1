"""Where a finished trial's wall time went, read from its own record.

    python benchmarks/trial_record.py RUN_DIR [RUN_DIR ...] [--chunk 100000]

Reads each run directory's ``metrics.csv`` (the trainer's clock ``charts/wall_time``, evaluations
and checkpoints included, and per row the seconds of its evaluation, ``charts/eval_time``, and of
the checkpoints written since the previous row, ``charts/checkpoint_time``) and its
``provenance.json`` (the CPU and precision of each stretch of training). Prints a Markdown table:
per trial, its wall time, env steps/s over the trial and in each ``--chunk`` of steps, and the
share of evaluation and checkpoints. Unlike ``trial_time.py`` it runs nothing, so it measures what
a sweep's trial actually did, beside whatever else ran on the machine then.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from harness.core.provenance import read_provenance, summary
from harness.core.rundir import METRICS_FILE
from reports.load import read_metrics

WALL_TIME = "charts/wall_time"


def read_record(run_dir: Path) -> pd.DataFrame:
    """A finished run's metrics as numbers; ``ValueError`` naming the file when it has no timed rows."""
    path = run_dir / METRICS_FILE
    if not path.is_file():
        raise ValueError(f"{run_dir}: no {METRICS_FILE} (is it a run directory?)")
    try:
        metrics = read_metrics(path)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    if metrics.empty or WALL_TIME not in metrics or pd.isna(metrics[WALL_TIME].iloc[-1]):
        raise ValueError(f"{path}: no rows with {WALL_TIME}")
    return metrics


def chunk_rates(metrics: pd.DataFrame, chunk: int) -> list[float | None]:
    """Env steps/s within each [k·chunk, (k+1)·chunk), from the rows nearest its edges."""
    points = [(0.0, 0.0), *zip(metrics["step"], metrics[WALL_TIME])]
    rates: list[float | None] = []
    last_step = points[-1][0]
    for lo in range(0, int(last_step), chunk):
        inside = [p for p in points if lo <= p[0] <= lo + chunk]
        if len(inside) < 2 or inside[-1][1] <= inside[0][1]:
            rates.append(None)
            continue
        rates.append((inside[-1][0] - inside[0][0]) / (inside[-1][1] - inside[0][1]))
    return rates


def describe_machine(run_dir: Path) -> str:
    """The CPU, precision and threads of the run's stretches of training, as reports name them."""
    segments = read_provenance(run_dir)
    if not segments:
        return "not recorded"
    return (f"{summary(segments, 'cpu')}, {summary(segments, 'precision')}, "
            f"{summary(segments, 'threads')} thread(s)")


def share(metrics: pd.DataFrame, key: str) -> str:
    """Seconds summed over a per-row timing column, and their share of the trial's wall time."""
    if key not in metrics or pd.isna(metrics[key].iloc[-1]):
        return "not recorded"  # a record from before the column existed
    seconds = metrics[key].sum()
    return f"{seconds:.1f} s ({100 * seconds / metrics[WALL_TIME].iloc[-1]:.1f}%)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories")
    parser.add_argument("--chunk", type=int, default=100_000, help="steps per rate column")
    args = parser.parse_args(argv)
    if args.chunk <= 0:
        parser.error(f"--chunk must be positive, got {args.chunk}")

    try:
        records = [(run, read_record(run)) for run in args.runs]
    except ValueError as e:
        parser.error(str(e))
    rates = {run: chunk_rates(metrics, args.chunk) for run, metrics in records}
    columns = max(len(r) for r in rates.values())
    chunk_heads = [f"{k * args.chunk // 1000}–{(k + 1) * args.chunk // 1000}k"
                   for k in range(columns)]
    print("| trial | CPU, precision | steps | wall time | env steps/s | " + " | ".join(chunk_heads)
          + " | evaluation | checkpoints |")
    print("|" + "---|" * (7 + columns))
    for run, metrics in records:
        wall, steps = metrics[WALL_TIME].iloc[-1], metrics["step"].iloc[-1]
        cells = [f"{r:.1f}" if r is not None else "–" for r in rates[run]]
        cells += [""] * (columns - len(cells))
        print(f"| {run.name} | {describe_machine(run)} | {steps:.0f} | {wall:.0f} s | {steps / wall:.1f} | "
              + " | ".join(cells) + f" | {share(metrics, 'charts/eval_time')} | "
              f"{share(metrics, 'charts/checkpoint_time')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

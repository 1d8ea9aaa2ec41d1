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
import csv
import json
import sys
from pathlib import Path


def read_rows(run_dir: Path) -> list[dict[str, float]]:
    """The metrics rows of a run as numbers (an empty cell is absent)."""
    path = run_dir / "metrics.csv"
    if not path.is_file():
        raise SystemExit(f"{run_dir}: no metrics.csv (is it a run directory?)")
    with path.open(newline="") as handle:
        rows = [{key: float(value) for key, value in row.items() if value not in ("", None)}
                for row in csv.DictReader(handle)]
    if not rows or "charts/wall_time" not in rows[-1]:
        raise SystemExit(f"{path}: no rows with charts/wall_time")
    return rows


def chunk_rates(rows: list[dict[str, float]], chunk: int) -> list[float | None]:
    """Env steps/s within each [k·chunk, (k+1)·chunk), from the rows nearest its edges."""
    points = [(0.0, 0.0)] + [(row["step"], row["charts/wall_time"]) for row in rows]
    rates: list[float | None] = []
    last_step = points[-1][0]
    for lo in range(0, int(last_step), chunk):
        inside = [p for p in points if lo <= p[0] <= lo + chunk]
        if len(inside) < 2 or inside[-1][1] <= inside[0][1]:
            rates.append(None)
            continue
        rates.append((inside[-1][0] - inside[0][0]) / (inside[-1][1] - inside[0][1]))
    return rates


def describe_cpu(run_dir: Path) -> str:
    path = run_dir / "provenance.json"
    if not path.is_file():
        return "not recorded"
    segments = json.loads(path.read_text())["segments"]
    kinds = {f"{s['cpu']} ({s.get('cpu_id', '?')}), {s['precision']}, {s['threads']} thread(s)"
             for s in segments}
    return "; ".join(sorted(kinds))


def share(rows: list[dict[str, float]], key: str) -> str:
    """Seconds summed over a per-row timing column, and their share of the trial's wall time."""
    if key not in rows[-1]:
        return "not recorded"  # a record from before the column existed
    seconds = sum(row.get(key, 0.0) for row in rows)
    return f"{seconds:.1f} s ({100 * seconds / rows[-1]['charts/wall_time']:.1f}%)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories")
    parser.add_argument("--chunk", type=int, default=100_000, help="steps per rate column")
    args = parser.parse_args(argv)
    if args.chunk <= 0:
        parser.error(f"--chunk must be positive, got {args.chunk}")

    records = [(run, read_rows(run)) for run in args.runs]
    columns = max(len(chunk_rates(rows, args.chunk)) for _, rows in records)
    chunk_heads = [f"{k * args.chunk // 1000}–{(k + 1) * args.chunk // 1000}k"
                   for k in range(columns)]
    print("| trial | CPU, precision | steps | wall time | env steps/s | " + " | ".join(chunk_heads)
          + " | evaluation | checkpoints |")
    print("|" + "---|" * (7 + columns))
    for run, rows in records:
        wall, steps = rows[-1]["charts/wall_time"], rows[-1]["step"]
        rates = chunk_rates(rows, args.chunk)
        cells = [f"{r:.1f}" if r is not None else "–" for r in rates]
        cells += [""] * (columns - len(cells))
        print(f"| {run.name} | {describe_cpu(run)} | {steps:.0f} | {wall:.0f} s | {steps / wall:.1f} | "
              + " | ".join(cells) + f" | {share(rows, 'charts/eval_time')} | "
              f"{share(rows, 'charts/checkpoint_time')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

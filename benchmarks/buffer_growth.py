"""Does a trial slow down as its replay buffer fills? One update and one checkpoint, at several fills.

    python benchmarks/buffer_growth.py [--task Walker2d-v5] [--config paper_text|default]
                                       [--fills 5000,250000,500000] [--updates 200] [--repeats 3]
                                       [--threads 1]

Builds the A-SILfD of a real trial (``Trainer.create``: expert demonstrations in B_e, the sweep's
configuration), then fills B_m with random transitions to each ``--fills`` size in turn and times
``--updates`` of its updates (sampling from the filled buffer, the gradient steps) and one write of
the trial's checkpoint (``Trainer.save_checkpoint``: every filled row of the buffers travels).
The fills alternate within each repeat, so the ratios hold on a machine whose speed drifts. Prints
a Markdown table of medians over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from trial_time import CONFIGS  # benchmarks/ is on the path when this runs as a script

from harness.core.provenance import cpu_name
from harness.core.rundir import CHECKPOINT_FILE
from harness.trial.config import RunConfig
from harness.trial.trainer import Trainer


def fill(buffer, size: int, rng: np.random.Generator) -> None:
    """Make ``buffer`` hold ``size`` random online transitions."""
    buffer.size = buffer.ptr = 0
    obs_dim, act_dim = buffer.obs.shape[1], buffer.actions.shape[1]
    buffer.extend({"obs": rng.standard_normal((size, obs_dim), dtype=np.float32),
                   "actions": rng.uniform(-1, 1, (size, act_dim)).astype(np.float32),
                   "rewards": rng.standard_normal(size, dtype=np.float32),
                   "next_obs": rng.standard_normal((size, obs_dim), dtype=np.float32),
                   "terminals": np.zeros(size, np.float32), "is_demo": np.zeros(size, np.bool_)})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="Walker2d-v5")
    parser.add_argument("--config", choices=list(CONFIGS), default="paper_text")
    parser.add_argument("--fills", default="5000,250000,500000")
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    fills = [int(x) for x in args.fills.split(",")]
    rng = np.random.default_rng(0)
    update_ms: dict[int, list[float]] = {n: [] for n in fills}
    checkpoint_s: dict[int, list[float]] = {n: [] for n in fills}
    checkpoint_mb: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        run = RunConfig(algo="asilfd", task=args.task, demos="expert", seed=0, steps=max(fills),
                        threads=args.threads, precision="fp32")
        trainer = Trainer.create(run, CONFIGS[args.config], Path(tmp) / "run", progress=False)
        trainer.pretrain()
        algo = trainer.algo
        if algo.replay.capacity < max(fills):
            parser.error(f"--fills: B_m holds at most {algo.replay.capacity} transitions")
        for _ in range(args.repeats):
            for n in fills:
                fill(algo.replay, n, rng)
                algo.update()  # the first update after a fill is not timed
                start = time.perf_counter()
                for _ in range(args.updates):
                    algo.update()
                update_ms[n].append((time.perf_counter() - start) / args.updates * 1e3)
                start = time.perf_counter()
                trainer.save_checkpoint()
                checkpoint_s[n].append(time.perf_counter() - start)
                checkpoint_mb[n] = (Path(tmp) / "run" / CHECKPOINT_FILE).stat().st_size / 2**20
    base = statistics.median(update_ms[fills[0]])
    print(f"CPU: {cpu_name()}; torch {torch.__version__}, {args.threads} thread(s), fp32; {args.task}, "
          f"{args.config}; {args.updates} updates x {args.repeats} repeats, medians\n")
    print("| B_m holds | ms per update | against the first fill | checkpoint write | checkpoint size |")
    print("|---|---|---|---|---|")
    for n in fills:
        ms = statistics.median(update_ms[n])
        print(f"| {n:,} | {ms:.2f} | {ms / base:.3f}x | {statistics.median(checkpoint_s[n]):.2f} s | "
              f"{checkpoint_mb[n]:.0f} MiB |")


if __name__ == "__main__":
    main()

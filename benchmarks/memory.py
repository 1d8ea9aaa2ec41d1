"""Peak memory (RSS) of one training process per task, at its worst: a full replay buffer.

    python benchmarks/memory.py [--algo asilfd] [--fill 1000000] [--tasks all]

For each task, in a fresh subprocess: build the algorithm at its defaults (buffer capacity
1M), fill the sample buffer B_m with ``--fill`` transitions (what a run holds after that many
steps; B_e keeps the demos plus one admitted trajectory per 10k steps, as runs here did at most),
do 50 updates, then write a checkpoint (which copies the filled rows) and report the process's
peak resident set size. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

CHUNK = 100_000


def measure(algo_name: str, task_name: str, fill: int) -> None:
    import torch

    from harness.core.files import atomic_torch_save
    from harness.core.tasks import get_task
    from harness.trial.registry import get_algo

    torch.set_num_threads(1)
    task = get_task(task_name)
    entry = get_algo(algo_name)
    algo = entry.cls(task.obs_dim, task.act_dim, 1.0, entry.make_config(task, {}), seed=0)
    rng = np.random.default_rng(0)

    def chunk(n: int) -> dict[str, np.ndarray]:
        return {"obs": rng.standard_normal((n, task.obs_dim), np.float32),
                "actions": rng.uniform(-1, 1, (n, task.act_dim)).astype(np.float32),
                "rewards": rng.standard_normal(n, np.float32),
                "next_obs": rng.standard_normal((n, task.obs_dim), np.float32),
                "terminals": np.zeros(n, np.float32), "is_demo": np.zeros(n, np.bool_)}

    for start in range(0, fill, CHUNK):
        algo.replay.extend(chunk(min(CHUNK, fill - start)))
    experience = getattr(algo, "experience", None)
    if experience is not None:  # A-SILfD: demos (4 × 1000) + one trajectory per 10k steps
        experience.storage.extend(chunk(4000 + fill // 10))
    for _ in range(50):
        algo.update()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "checkpoint.pt"
        atomic_torch_save({"algo": algo.state_dict()}, path)
        size = path.stat().st_size
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB → GiB
    print(f"| {algo_name} | {task_name} | {fill:,} | {peak:.2f} | {size / 2**20:.0f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", default="asilfd")
    parser.add_argument("--fill", type=int, default=1_000_000, help="transitions in B_m")
    parser.add_argument("--tasks", default="all", help="comma-separated, or 'all'")
    parser.add_argument("--child", nargs=2, metavar=("ALGO", "TASK"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        measure(*args.child, args.fill)
        return
    from harness.core.tasks import TASKS

    tasks = list(TASKS) if args.tasks == "all" else args.tasks.split(",")
    print("| algorithm | task | transitions in B_m | peak RSS (GiB) | checkpoint (MiB) |")
    print("|---|---|---|---|---|")
    for task in tasks:
        subprocess.run([sys.executable, __file__, "--child", args.algo, task, "--fill", str(args.fill)],
                       check=True)


if __name__ == "__main__":
    main()

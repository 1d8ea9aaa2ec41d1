"""``harness sweep NAME --estimate``: the wall time of a grid on the local machine, before launching it.

Each distinct configuration of the grid (algorithm × task × variant: what sets a trial's speed;
seeds and demo sets do not) is probed once on the local machine (``harness.trial.probe``: a few hundred
online, pre-training and evaluation steps at the trial's threads, precision and device). A trial's
time is then its budget at those rates, evaluations taken at full episode length, so the estimate
errs long for tasks whose episodes end early. The grid's wall time packs the trials, longest first,
onto the free slots of N machines like the local one (``cpu_count // resources.cpu`` slots each).

Probes run one at a time, each named as it starts; trials side by side slow each other somewhat
(BENCHMARKS.md), which the estimate does not include. The configurations are counted without
building the grid's trials (``grid.configurations``), and a grid of more than
``MAX_CONFIGURATIONS`` is refused at once, to be narrowed with ``--only``. Nothing is written and
no trial is launched.
"""

from __future__ import annotations

import heapq
import os
import time
from collections.abc import Sequence
from typing import Any

from harness.core.tasks import get_task
from harness.sweep.grid import Trial
from harness.trial.device import resolve_device
from harness.trial.probe import Rates, probe, random_demos, trial_seconds
from harness.trial.registry import get_algo

PROBE_STEPS = 200


def wall_time(durations: Sequence[float], slots: int) -> float:
    """Longest-first list scheduling of ``durations`` on ``slots`` parallel slots."""
    loads = [0.0] * max(slots, 1)
    for d in sorted(durations, reverse=True):
        heapq.heapreplace(loads, loads[0] + d)
    return max(loads)


def hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


MAX_CONFIGURATIONS = 50
"""configurations one estimate probes at most (each probe takes seconds to a minute): a larger
grid is refused at once with its count, to be narrowed with --only, rather than probed for hours"""


def _print(*args: Any) -> None:
    print(*args, flush=True)  # each probe's line as it starts, also into a pipe


def estimate(configurations: Sequence[tuple[Trial, int]], trial_cpus: int, machines: Sequence[int] = (1, 4, 16),
             steps: int = PROBE_STEPS, log=_print) -> dict[str, Any]:
    """Probe each configuration (``grid.configurations``: its first trial and its number of
    trials), print the table and return its numbers."""
    log(f"probing {len(configurations)} configurations ({steps} steps each) on {os.cpu_count()} CPUs ...")
    rows, durations = [], []
    for number, (first, count) in enumerate(configurations, 1):
        algo, task, variant = first.algo, first.task, first.variant
        log(f"  {number}/{len(configurations)}: {algo} {task} {variant}")
        started = time.perf_counter()
        demos = random_demos(task) if get_algo(algo).cls.uses_demos else None
        rates: Rates = probe(algo, task, first.overrides, demos, first.run.threads, first.run.precision,
                             resolve_device(first.run.device), steps=steps)
        params = get_algo(algo).make_config(get_task(task), first.overrides)
        each = trial_seconds(rates, params, first.run.steps, first.run.eval_every, first.run.eval_episodes)
        durations += [each] * count
        rows.append((algo, task, variant, count, rates, each, time.perf_counter() - started))
    slots = max((os.cpu_count() or 1) // max(trial_cpus, 1), 1)
    log("")
    log("| algorithm | task | variant | trials | env steps/s | pre-train steps/s | eval steps/s | per trial |")
    log("|---|---|---|---|---|---|---|---|")
    for algo, task, variant, n, r, each, _ in rows:
        pre = "–" if r.pretrain_steps != r.pretrain_steps else f"{r.pretrain_steps:.0f}"  # nan: none
        log(f"| {algo} | {task} | {variant} | {n} | {r.env_steps:.1f} | {pre} | {r.eval_steps:.0f} | {hours(each)} |")
    total = sum(durations)
    log("")
    log(f"{len(durations)} trials, {hours(total)} of trial time; {slots} trial(s) at a time per machine "
        f"({os.cpu_count()} CPUs, resources.cpu {trial_cpus})")
    walls = {n: wall_time(durations, n * slots) for n in machines}
    for n, wall in walls.items():
        log(f"  on {n} machine{'s' if n > 1 else ''} like this one: {hours(wall)}")
    return {"trial_seconds": durations, "total_seconds": total, "slots": slots, "wall_seconds": walls}

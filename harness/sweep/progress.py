"""The live progress view of a sweep: a Ray Tune callback that prints a short table.

Every ``refresh`` seconds (and whenever a trial ends) it prints the counts of pending,
running, done and failed trials, elapsed time and an estimate of the time left, then one line
per running or failed trial (and the last few that finished) with its step and last
evaluation return. The estimate is the steps still to run divided by the steps per second
the sweep has made so far in this launch.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

from ray.tune import Callback

from harness.sweep.worker import tune_trial_id

SHOW_DONE = 3  # finished trials listed under the running ones


def _clock(seconds: float) -> str:
    seconds = int(max(seconds, 0))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class ProgressView(Callback):
    """``trials``: ``{trial_id: (steps, start_step)}`` of the trials this launch runs;
    ``already_done``: trials of the sweep finished in earlier launches."""

    def __init__(self, title: str, trials: dict[str, tuple[int, int]], already_done: int = 0,
                 refresh: float = 10.0, stopping: Callable[[], bool] | None = None):
        self.title = title
        self.stopping = stopping
        """whether the sweep is being stopped (``stop.py``): a trial that ends then is "stopped"
        at its step, not done"""
        self.steps = {t: s for t, (s, _) in trials.items()}
        self.start_step = {t: s0 for t, (_, s0) in trials.items()}
        self.step = dict(self.start_step)
        self.returns: dict[str, float] = {}
        self.status = dict.fromkeys(trials, "pending")
        self.retries: dict[str, int] = {}
        self.finished_order: list[str] = []
        self.already_done = already_done
        self.refresh = refresh
        self.started = time.time()
        self.last_print = 0.0
        self.last_rows: list[str] = []

    # -------------------------------------------------------------- Tune's hooks
    def on_trial_start(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        self.status[tune_trial_id(trial)] = "running"

    def on_trial_result(self, iteration: int, trials: list, trial: Any, result: dict, **info: Any) -> None:
        tid = tune_trial_id(trial)
        self.status[tid] = "running"
        if "step" in result:
            self.step[tid] = int(result["step"])
        if result.get("eval/return_mean") is not None:
            self.returns[tid] = float(result["eval/return_mean"])

    def on_trial_recover(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        tid = tune_trial_id(trial)
        self.retries[tid] = self.retries.get(tid, 0) + 1
        self.status[tid] = "retrying"
        self.print_table(force=True)

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        tid = tune_trial_id(trial)
        if self.stopping is not None and self.stopping():
            self.status[tid] = "stopped"
            self.print_table(force=True)
            return
        self.status[tid] = "done"
        self.step[tid] = self.steps[tid]
        self.finished_order.append(tid)
        self.print_table(force=True)

    def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        self.status[tune_trial_id(trial)] = "failed"
        self.print_table(force=True)

    def on_step_end(self, iteration: int, trials: list, **info: Any) -> None:
        self.print_table()

    def on_experiment_end(self, trials: list, **info: Any) -> None:
        if self.lines()[1:] != self.last_rows:  # the last trial's end already printed the final table
            self.print_table(force=True)

    # -------------------------------------------------------------- the table
    def eta(self) -> float | None:
        made = sum(self.step[t] - self.start_step[t] for t in self.step)
        left = sum(self.steps[t] - self.step[t] for t in self.step
                   if self.status[t] not in ("done", "failed", "stopped"))
        elapsed = time.time() - self.started
        if made <= 0 or elapsed <= 0:
            return None
        return left / (made / elapsed)

    def lines(self) -> list[str]:
        counts = {s: 0 for s in ("pending", "running", "retrying", "done", "failed", "stopped")}
        for s in self.status.values():
            counts[s] += 1
        total = len(self.status) + self.already_done
        done = counts["done"] + self.already_done
        eta = self.eta()
        head = (f"{self.title} · {done}/{total} done, {counts['running'] + counts['retrying']} running, "
                f"{counts['pending']} pending, {counts['failed']} failed"
                + (f", {counts['stopped']} stopped" if counts["stopped"] else "") + " · "
                f"{_clock(time.time() - self.started)} elapsed · ETA {_clock(eta) if eta is not None else '—'}")
        shown = [t for t, s in self.status.items() if s in ("running", "retrying", "failed", "stopped")]
        shown += self.finished_order[-SHOW_DONE:]
        if not shown:
            return [head]
        width = max(len(t) for t in shown)
        out = [head]
        for t in shown:
            ret = f"{self.returns[t]:9.1f}" if t in self.returns else f"{'—':>9}"
            retry = f" (retry {self.retries[t]})" if self.retries.get(t) else ""
            out.append(f"  {t:<{width}}  {self.status[t]:<8}  {self.step[t]:>8}/{self.steps[t]:<8}  "
                       f"return {ret}{retry}")
        return out

    def print_table(self, force: bool = False) -> None:
        now = time.time()
        if not force and now - self.last_print < self.refresh:
            return
        self.last_print = now
        lines = self.lines()
        self.last_rows = lines[1:]
        print("\n".join(lines), file=sys.stderr, flush=True)

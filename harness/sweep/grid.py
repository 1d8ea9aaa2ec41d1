"""The grid of a sweep: its trials, each with its id and resolved configuration.

A trial id names the trial's run directory ``<sweep dir>/trials/<trial id>/``; ids follow the one
rule of ``harness.core.rundir.safe_id``, so a sweep started by an earlier version resumes into the
same directories.
"""

from __future__ import annotations

import fnmatch
import itertools
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from harness.core.errors import HarnessError, suggest
from harness.core.rundir import demos_tag, safe_id
from harness.core.tasks import get_task
from harness.sweep.budgets import Budget, scale_params, with_steps
from harness.sweep.errors import SweepError
from harness.sweep.schema import Sweep, Variant, read_sweep_file
from harness.trial.config import RunConfig, build, resolve_run_precision, to_dict
from harness.trial.registry import get_algo
from harness.tune.tuned import resolve_tuned


@dataclass(frozen=True)
class Trial:
    """One cell of the grid: a run directory ``trials/<trial_id>/`` of the sweep."""

    trial_id: str
    algo: str
    task: str
    demos: str
    seed: int
    variant: str
    overrides: dict[str, Any]
    """the algorithm parameters that differ from its (per-task) defaults, budget scaling included"""
    run: RunConfig

    def meta(self, sweep: str, budget: str) -> dict[str, Any]:
        """``trial.json`` (docs/results.md)."""
        return {"sweep": sweep, "trial_id": self.trial_id, "algo": self.algo, "task": self.task,
                "demos": self.demos, "seed": self.seed, "variant": self.variant,
                "overrides": self.overrides, "budget": budget, "steps": self.run.steps}

    def to_dict(self) -> dict[str, Any]:
        return {"trial_id": self.trial_id, "algo": self.algo, "task": self.task, "demos": self.demos,
                "seed": self.seed, "variant": self.variant, "overrides": self.overrides,
                "run": to_dict(self.run)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Trial:
        """A trial stored in ``sweep.json``: malformed entries fail as ``SweepError``."""
        try:
            return cls._from_dict(d)
        except (KeyError, TypeError, ValueError) as e:
            raise SweepError(f"sweep.json: trial entry {str(d)[:80]!r} is malformed ({e!r})") from e

    @classmethod
    def _from_dict(cls, d: dict[str, Any]) -> Trial:
        return cls(d["trial_id"], d["algo"], d["task"], d["demos"], int(d["seed"]), d["variant"],
                   dict(d["overrides"]), build(RunConfig, d["run"], where=f"trial {d['trial_id']}"))


def load_sweep(name_or_path: str | Path) -> Sweep:
    """A sweep file, read and checked, with every parameter resolved for every algorithm it
    reaches (the whole grid is expanded once, so a bad value fails here)."""
    sweep = read_sweep_file(name_or_path)
    expand(sweep, sweep.budget)
    return sweep


def effective_budget(sweep: Sweep, budget: str, steps: int | None = None) -> Budget:
    if budget not in sweep.budgets:
        raise SweepError(f"sweep {sweep.name}: unknown budget {budget!r}.{suggest(budget, list(sweep.budgets))}")
    return with_steps(sweep.budgets[budget], steps)


def trial_id(algo: str, task: str, demos: str, variant: str, seed: int) -> str:
    parts = [algo, task, demos_tag(demos)] + ([variant] if variant != "default" else []) + [f"s{seed}"]
    return safe_id(parts)


def grid_size(sweep: Sweep) -> int:
    """The number of trials of the grid, counted without resolving any."""
    return sum(len(sweep.tasks) * (len(sweep.demos) if get_algo(a).cls.uses_demos else 1) * len(sweep.seeds)
               * max(1, sum(v.algorithms is None or a in v.algorithms for v in sweep.variants))
               for a in sweep.algorithms)


def check_size(sweep: Sweep) -> None:
    size = grid_size(sweep)
    if size > sweep.max_trials:  # counted before any config is resolved
        raise SweepError(f"sweep file {sweep.source}: the grid has {size} trials, more than max_trials "
                         f"{sweep.max_trials}; set max_trials: {size} in the file if that is meant")


def expand(sweep: Sweep, budget_name: str, steps: int | None = None, demos_dir: str | None = None,
           precision: str | None = None, used: set[str] | None = None) -> list[Trial]:
    """Every trial of the grid, each config resolved and checked (errors name the sweep file);
    ``steps`` and ``precision`` replace the budget's and the file's where given. ``used``: a part of
    a grid is expanded, and the budget patterns it uses are added there (not checked here)."""
    budget = effective_budget(sweep, budget_name, steps)
    check_size(sweep)
    used_patterns: set[str] = set() if used is None else used
    device = "cuda" if sweep.resources.gpu > 0 else "cpu"
    precision = precision or sweep.precision
    trials: list[Trial] = []
    seen: dict[str, str] = {}  # trial id → its demos
    for algo in sweep.algorithms:
        entry = get_algo(algo)
        variants = [v for v in sweep.variants if v.algorithms is None or algo in v.algorithms]
        if not variants:
            variants = [Variant("default", {})]
        demo_sets = sweep.demos if entry.cls.uses_demos else ("none",)
        resolved: dict[tuple[str, str], dict[str, Any]] = {}  # (task, variant) → overrides
        for task, demos, variant, seed in itertools.product(sweep.tasks, demo_sets, variants, sweep.seeds):
            if (task, variant.name) not in resolved:  # a config depends on neither demos nor seed
                resolved[task, variant.name] = _resolve(sweep, entry, algo, task, variant, budget, used_patterns)
            overrides = resolved[task, variant.name]
            tid = trial_id(algo, task, demos, variant.name, seed)
            if tid in seen:
                if seen[tid] != demos:  # e.g. two demo files with the same name in other folders
                    raise SweepError(f"sweep file {sweep.source}: demos {seen[tid]!r} and {demos!r} give "
                                     f"the same trial id {tid!r}; rename one of the files")
                continue  # the same trial listed twice
            seen[tid] = demos
            run = RunConfig(
                algo=algo, task=task, demos=demos, demos_dir=demos_dir, seed=seed, steps=budget.steps,
                eval_every=min(budget.eval_every, budget.steps), eval_episodes=budget.eval_episodes,
                checkpoint_every=budget.checkpoint_every, threads=sweep.resources.cpu,
                device=device, precision=precision, compile=sweep.compile,
            )
            if precision == "auto":  # resolved at the first trial, for all: one read of the CPU's flags
                run = resolve_run_precision(run, device)
                precision = run.precision
            trials.append(Trial(tid, algo, task, demos, seed, variant.name, _plain(overrides), run))
    if used is None:
        check_patterns(sweep, budget_name, budget, used_patterns)
    return trials


def check_patterns(sweep: Sweep, budget_name: str, budget: Budget, used: set[str]) -> None:
    unused = [p for p in (*budget.scale, *budget.cap) if p not in used]
    if unused:
        raise SweepError(f"sweep file {sweep.source}: budgets.{budget_name}: {unused[0]!r} names no "
                         f"parameter of {', '.join(sweep.algorithms)}")


def configurations(sweep: Sweep, budget_name: str, steps: int | None = None, demos_dir: str | None = None,
                   precision: str | None = None, only: dict[str, set[str]] | None = None,
                   limit: int | None = None) -> list[tuple[Trial, int]]:
    """The grid's distinct configurations (algorithm × task × variant: what sets a trial's speed),
    each as its first trial and the number of trials it has after ``only`` (``select``'s rule):
    what ``--estimate`` needs, counted without building every trial of a large grid. More than
    ``limit`` configurations are refused before any is resolved."""
    only = only or {}
    check_size(sweep)
    budget = effective_budget(sweep, budget_name, steps)
    used: set[str] = set()
    variant_names = {v.name for v in sweep.variants} or {"default"}
    for key, present in (("algo", set(sweep.algorithms)), ("task", set(sweep.tasks)),
                         ("demos", set(sweep.demos) | {"none"}), ("seed", {str(x) for x in sweep.seeds}),
                         ("variant", variant_names | {"default"})):
        missing = sorted(only.get(key, set()) - present)
        if missing:
            raise SweepError(f"--only {key}={missing[0]}: no trial has it.{suggest(missing[0], sorted(present))}")

    def keep(key: str, value: Any) -> bool:
        return key not in only or str(value) in only[key]

    seeds = [x for x in sweep.seeds if keep("seed", x)]
    candidates = []
    for algo in (a for a in sweep.algorithms if keep("algo", a)):
        uses_demos = get_algo(algo).cls.uses_demos
        demo_sets = [d for d in (sweep.demos if uses_demos else ("none",)) if keep("demos", d)]
        variants = [v for v in sweep.variants if v.algorithms is None or algo in v.algorithms]
        candidates += [(algo, task, variant, demo_sets, bool(variants))
                       for task in sweep.tasks if keep("task", task)
                       for variant in (variants or [Variant("default", {})]) if keep("variant", variant.name)]
    if limit is not None and len(candidates) > limit and "trial" not in only:
        raise SweepError(f"the grid has {len(candidates)} configurations (algorithm × task × variant) to probe, more "
                         f"than {limit} (each probe takes seconds to a minute); pick some with --only, e.g. "
                         "--only algo=NAME,task=NAME")
    out: list[tuple[Trial, int]] = []
    for algo, task, variant, demo_sets, has_variants in candidates:
        ids = {trial_id(algo, task, d, variant.name, x) for d in demo_sets for x in seeds}
        count = len(ids & only["trial"]) if "trial" in only else len(ids)
        if not count:
            continue
        one = replace(sweep, algorithms=(algo,), tasks=(task,), demos=tuple(demo_sets) or sweep.demos,
                      seeds=tuple(seeds[:1]), variants=(variant,) if has_variants else ())
        first = expand(one, budget_name, steps, demos_dir, precision, used)
        if "trial" in only:
            first = [t for t in expand(replace(one, seeds=tuple(seeds)), budget_name, steps, demos_dir,
                                       precision, used) if t.trial_id in only["trial"]] or first
        out.append((first[0], count))
    if not only:  # a part of the grid need not use every pattern
        check_patterns(sweep, budget_name, budget, used)
    return out


def _resolve(sweep: Sweep, entry: Any, algo: str, task: str, variant: Variant, budget: Budget,
             used_patterns: set[str]) -> dict[str, Any]:
    """The overrides of one configuration (algorithm × task × variant), resolved and checked;
    adds the budget's scale/cap patterns it uses to ``used_patterns``."""
    where = f"sweep file {sweep.source}: {algo} on {task}, variant {variant.name}"
    overrides = {**sweep.params.get("all", {}), **sweep.params.get(algo, {}), **variant.params}
    try:
        overrides = resolve_tuned(overrides, task, budget.steps)
        params = entry.make_config(get_task(task), overrides)
        scaled = scale_params(params, budget)
        if scaled:
            overrides = {**overrides, **scaled}
            entry.make_config(get_task(task), overrides)
    except HarnessError as e:
        raise SweepError(f"{where}: {e}") from None
    used_patterns.update(p for p in (*budget.scale, *budget.cap)
                         if any(fnmatch.fnmatchcase(f, p) for f in to_dict(params)))
    return overrides


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


ONLY_OR = re.compile(r"[+|]")


def parse_only(texts: list[str]) -> dict[str, set[str]]:
    """``["task=Hopper-v5,algo=asilfd+redq"]`` → {"task": {...}, "algo": {...}}: a trial is kept
    when it matches every key, and a key when it matches one of its values. Values are separated
    by ``+`` (which no shell touches), or by ``|`` inside quotes; a key given twice adds values."""
    keys = ("algo", "task", "demos", "seed", "variant", "trial")
    out: dict[str, set[str]] = {}
    for text in texts:
        pairs = [p.strip() for p in text.split(",") if p.strip()]
        if not pairs:  # `--only ,,,` would otherwise select the whole grid
            raise SweepError(f"--only {text!r} names no key=value (keys: {', '.join(keys)})")
        for pair in pairs:
            key, sep, value = pair.partition("=")
            key = key.strip()
            if not sep or not value:
                raise SweepError(f"--only {pair!r} is not of the form key=value (keys: {', '.join(keys)})")
            if key not in keys:
                raise SweepError(f"--only: unknown key {key!r}.{suggest(key, list(keys))}")
            values = {v.strip() for v in ONLY_OR.split(value)}
            if "" in values:
                raise SweepError(f"--only {pair!r} has an empty value")
            out.setdefault(key, set()).update(values)
    return out


def select(trials: list[Trial], only: dict[str, set[str]]) -> list[Trial]:
    def value(t: Trial, key: str) -> str:
        return t.trial_id if key == "trial" else str(getattr(t, key))

    for key, wanted in only.items():
        present = {value(t, key) for t in trials}
        missing = sorted(wanted - present)
        if missing and key != "trial":
            raise SweepError(f"--only {key}={missing[0]}: no trial has it.{suggest(missing[0], sorted(present))}")
    return [t for t in trials if all(value(t, k) in wanted for k, wanted in only.items())]

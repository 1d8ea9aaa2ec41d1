"""Named grids of trials: the sweep-file schema, budgets, and the ``harness sweep`` command.

A sweep file (``sweeps/<name>.yaml``, or any path) describes algorithms × tasks × demo sets ×
seeds × variants, with per-algorithm parameters, step budgets and the resources of one trial::

    name: ablation_ratio            # optional, default: the file's stem; names the results folder
    description: Figure 6, ratio α of B_e in each batch
    algorithms: [asilfd]            # names from `harness algos`
    tasks: [Hopper-v5, Walker2d-v5]
    demos: [expert]                 # demo sets (methods that use no demos run once, as 'none')
    seeds: [10, 20, 30]
    params:                         # parameter overrides: `all` algorithms, or one by name
      all: {hidden: [256, 256]}
      asilfd: {lambda: tuned}       # `lambda: tuned`: the λ schedule of `harness tune lambda`
    variants:                       # named override sets; one shorthand key → one variant a value:
      ratio: [0, 0.25, 0.5, 0.75]   #   ratio=0, ratio=0.25, ... (several keys: their product)
    # or explicitly:  variants: [{name: no_constraint, params: {constraint: false},
    #                             algorithms: [asilfd]}]
    budget: paper                   # default of --budget
    budgets:                        # change the built-in budgets (below) key by key, or add one
      smoke: {steps: 2000}
    resources: {cpu: 1, gpu: 0}     # per trial; torch uses `cpu` threads
    precision: fp32                 # of the updates: fp32, or bf16 (harness run --precision)

Budgets set the run length, the evaluation cadence and how a reduced budget shrinks the
parameters that are themselves budgets: ``scale`` multiplies the resolved value of every
parameter whose name matches a pattern (``*_steps``: start, behaviour-cloning and pre-training
steps), ``cap`` bounds one (``utd`` of UTD-heavy variants). Networks and every other
hyperparameter are the method's own. Overrides resolve in this order, later winning: the
algorithm's defaults and per-task defaults, ``params.all``, ``params.<algo>``, the variant, then
the budget's ``scale`` and ``cap``.

Running a sweep (Ray Tune, tracking, resume) is ``harness/sweep_driver.py``.
"""

from __future__ import annotations

import argparse
import fnmatch
import importlib.resources
import itertools
import re
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from algorithms.precision import PRECISIONS
from harness.config import ConfigError, RunConfig, build, read_yaml, to_dict
from harness.envs import HarnessError, get_task, suggest

SAFE_NAME = re.compile(r"[A-Za-z0-9_.=,+-]+")
PAPER_STEPS = 500_000
"""the paper's online budget; a sweep with fewer steps (or a scaled budget) is 'reduced'"""


class SweepError(ConfigError):
    """A sweep file or a sweep option that cannot be used; the message names file and key."""


# ---------------------------------------------------------------------- schema
@dataclass(frozen=True)
class Budget:
    steps: int
    """online environment steps of every trial"""
    eval_every: int
    """environment steps between evaluations"""
    eval_episodes: int
    """episodes per evaluation"""
    checkpoint_every: int
    """environment steps between checkpoints"""
    scale: dict[str, float] = field(default_factory=dict)
    """parameter-name pattern → factor on the resolved value (ints: rounded, at least 1 unless 0)"""
    cap: dict[str, float] = field(default_factory=dict)
    """parameter-name pattern → upper bound on the resolved value"""
    note: str = ""
    """what the budget is for, shown on screen and kept in sweep.json"""

    def reduced(self) -> bool:
        """Anything less than the paper's protocol: fewer steps, scaled or capped parameters, or
        sparser evaluation."""
        return (self.steps < PAPER_STEPS or bool(self.scale) or bool(self.cap)
                or self.eval_every > 2000 or self.eval_episodes < 10)

    def describe(self) -> str:
        """One line: how this budget differs from the paper's protocol."""
        parts = [f"{self.steps} steps (paper {PAPER_STEPS})"]
        if self.eval_every > 2000 or self.eval_episodes < 10:
            parts.append(f"evaluation every {self.eval_every} steps over {self.eval_episodes} episodes "
                         "(paper: 2000, 10)")
        if self.scale:
            parts.append("scaled " + ", ".join(f"{p}×{f:g}" for p, f in self.scale.items()))
        if self.cap:
            parts.append("capped " + ", ".join(f"{p}≤{c:g}" for p, c in self.cap.items()))
        return "; ".join(parts)


# The built-in budgets; a sweep file's `budgets:` changes them key by key or adds its own.
DEFAULT_BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {
        # 48 trials of paper_table1 in about 15 minutes on 2 cores (2 trials at a time, ~30 s each).
        "steps": 1000, "eval_every": 500, "eval_episodes": 2, "checkpoint_every": 500,
        "scale": {"start_steps": 0.025, "*_steps": 0.01}, "cap": {"utd": 2},
        "note": "smoke test of the plumbing: 1000 steps, 250 random start steps, pre-training "
                "steps ÷100, UTD ≤ 2; learning curves mean nothing at this budget",
    },
    "short": {
        "steps": 50_000, "eval_every": 5000, "eval_episodes": 5, "checkpoint_every": 10_000,
        "scale": {"*_steps": 0.2},
        "note": "a tenth of the paper's budget, with start and pre-training steps scaled alike",
    },
    "paper": {
        "steps": PAPER_STEPS, "eval_every": 2000, "eval_episodes": 10, "checkpoint_every": 10_000,
        "note": "the paper's budget and evaluation protocol; meant for a cluster",
    },
}


@dataclass(frozen=True)
class Variant:
    name: str
    """names the trial's overrides in results and figures (e.g. ratio=0.5)"""
    params: dict[str, Any]
    """parameter overrides"""
    algorithms: tuple[str, ...] | None = None
    """the algorithms it applies to (None: all of the sweep's)"""


@dataclass(frozen=True)
class Resources:
    cpu: int = 1
    """CPUs of one trial, and its torch threads"""
    gpu: float = 0
    """GPUs of one trial (a fraction shares one); above 0 the trial trains on cuda"""


@dataclass(frozen=True)
class Sweep:
    name: str
    source: str
    """the file it was read from"""
    algorithms: tuple[str, ...]
    tasks: tuple[str, ...]
    demos: tuple[str, ...] = ("expert",)
    seeds: tuple[int, ...] = (10, 20, 30)
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    variants: tuple[Variant, ...] = ()
    budget: str = "paper"
    budgets: dict[str, Budget] = field(default_factory=dict)
    resources: Resources = Resources()
    description: str = ""
    precision: str = "fp32"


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
        return cls(d["trial_id"], d["algo"], d["task"], d["demos"], int(d["seed"]), d["variant"],
                   dict(d["overrides"]), build(RunConfig, d["run"], where=f"trial {d['trial_id']}"))


# ---------------------------------------------------------------------- reading a sweep file
TOP_KEYS = ("name", "description", "algorithms", "tasks", "demos", "seeds", "params", "variants",
            "budget", "budgets", "resources", "precision")
BUDGET_KEYS = ("steps", "eval_every", "eval_episodes", "checkpoint_every", "scale", "cap", "note")


class _Reader:
    """Type checks whose errors name the file, the key and the problem."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, problem: str) -> SweepError:
        return SweepError(f"sweep file {self.path}: {key}: {problem}")

    def keys(self, data: Any, key: str, allowed: tuple[str, ...]) -> dict[str, Any]:
        data = self.mapping(data, key)
        for k in data:
            if k not in allowed:
                where = f"{key}.{k}" if key else str(k)
                raise self.fail(where, f"unknown key.{suggest(str(k), list(allowed))}")
        return data

    def mapping(self, value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key or "(top level)", f"must be a mapping, not {_kind(value)}")
        for k in value:
            if not isinstance(k, str):
                raise self.fail(key, f"key {k!r} must be a string")
        return value

    def strings(self, value: Any, key: str) -> tuple[str, ...]:
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not value:
            raise self.fail(key, f"must be a non-empty list of names, not {_kind(value)}")
        for v in value:
            if not isinstance(v, str):
                raise self.fail(key, f"{v!r} is not a name (a string)")
        if len(set(value)) != len(value):
            raise self.fail(key, "lists a name twice")
        return tuple(value)

    def integer(self, value: Any, key: str, minimum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, not {_kind(value)} {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be at least {minimum}, got {value}")
        return value

    def number(self, value: Any, key: str, minimum: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, not {_kind(value)} {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be at least {minimum}, got {value}")
        return float(value)

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, not {_kind(value)}")
        return value


def _kind(value: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "a string", type(None): "empty"}.get(
        type(value), type(value).__name__)


def available_sweeps() -> list[str]:
    """Names of the sweep files shipped in the ``sweeps`` package."""
    root = importlib.resources.files("sweeps")
    return sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml"))


def find_sweep_file(name: str) -> Path:
    """A path to a YAML file, or the name of one in the ``sweeps`` package."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise SweepError(f"sweep file {path} does not exist")
        return path
    resource = importlib.resources.files("sweeps") / f"{name}.yaml"
    if not resource.is_file():
        raise SweepError(f"unknown sweep {name!r}.{suggest(name, available_sweeps())} "
                         "(or give the path of a sweep file)")
    return Path(str(resource))


def load_sweep(name_or_path: str | Path) -> Sweep:
    from harness.registry import ALGORITHMS

    path = find_sweep_file(str(name_or_path))
    r = _Reader(path)
    try:
        raw = read_yaml(path)
    except ConfigError as e:
        raise SweepError(str(e).replace("config file", "sweep file", 1)) from None
    data = r.keys(raw, "", TOP_KEYS)
    for required in ("algorithms", "tasks"):
        if required not in data:
            raise r.fail(required, "missing (the sweep needs algorithms and tasks)")
    name = r.string(data.get("name", path.stem), "name")
    if not SAFE_NAME.fullmatch(name):
        raise r.fail("name", f"{name!r} must be a plain word (letters, digits, _ . = , + -)")
    algorithms = r.strings(data["algorithms"], "algorithms")
    for algo in algorithms:
        if algo not in ALGORITHMS:
            raise r.fail("algorithms", f"unknown algorithm {algo!r}.{suggest(algo, list(ALGORITHMS))}")
    tasks = r.strings(data["tasks"], "tasks")
    for task in tasks:
        try:
            get_task(task)
        except HarnessError as e:
            raise r.fail("tasks", str(e)) from None
    demos = r.strings(data.get("demos", ["expert"]), "demos")
    seeds_raw = data.get("seeds", [10, 20, 30])
    if not isinstance(seeds_raw, list) or not seeds_raw:
        raise r.fail("seeds", f"must be a non-empty list of integers, not {_kind(seeds_raw)}")
    seeds = tuple(r.integer(s, "seeds", 0) for s in seeds_raw)
    if len(set(seeds)) != len(seeds):
        raise r.fail("seeds", "lists a seed twice")

    params = r.mapping(data.get("params") or {}, "params")
    for key, overrides in params.items():
        if key != "all" and key not in algorithms:
            raise r.fail(f"params.{key}", f"is neither 'all' nor one of the sweep's algorithms "
                         f"({', '.join(algorithms)}).{suggest(key, ['all', *algorithms])}")
        r.mapping(overrides, f"params.{key}")

    variants = _read_variants(r, data.get("variants"), algorithms)

    budgets = {k: dict(v) for k, v in DEFAULT_BUDGETS.items()}
    for bname, values in r.mapping(data.get("budgets") or {}, "budgets").items():
        if not SAFE_NAME.fullmatch(bname):
            raise r.fail(f"budgets.{bname}", "a budget name must be a plain word")
        values = r.keys(values, f"budgets.{bname}", BUDGET_KEYS)
        if bname not in budgets:
            missing = [k for k in ("steps", "eval_every", "eval_episodes", "checkpoint_every") if k not in values]
            if missing:
                raise r.fail(f"budgets.{bname}", f"a new budget needs {', '.join(missing)}")
            budgets[bname] = {}
        budgets[bname].update(values)
    built = {b: _read_budget(r, f"budgets.{b}", v) for b, v in budgets.items()}
    budget = r.string(data.get("budget", "paper"), "budget")
    if budget not in built:
        raise r.fail("budget", f"unknown budget {budget!r}.{suggest(budget, list(built))}")

    precision = r.string(data.get("precision", "fp32"), "precision")
    if precision not in PRECISIONS:
        raise r.fail("precision", f"{precision!r} is not one of {', '.join(PRECISIONS)}")
    res = r.keys(data.get("resources") or {}, "resources", ("cpu", "gpu"))
    resources = Resources(cpu=r.integer(res.get("cpu", 1), "resources.cpu", 1),
                          gpu=r.number(res.get("gpu", 0), "resources.gpu", 0))
    sweep = Sweep(name=name, source=str(path), algorithms=algorithms, tasks=tasks, demos=demos,
                  seeds=seeds, params=params, variants=variants, budget=budget, budgets=built,
                  resources=resources, description=r.string(data.get("description", ""), "description"),
                  precision=precision)
    # Every parameter must exist for every algorithm it reaches: resolve the whole grid once.
    expand(sweep, budget)
    return sweep


def _read_variants(r: _Reader, raw: Any, algorithms: tuple[str, ...]) -> tuple[Variant, ...]:
    if raw is None:
        return ()
    if isinstance(raw, dict):  # shorthand: {param: [values]} → the product of the values
        r.mapping(raw, "variants")
        axes = []
        for key, values in raw.items():
            if not isinstance(values, list) or not values:
                raise r.fail(f"variants.{key}", f"must be a non-empty list of values, not {_kind(values)}")
            axes.append([(key, v) for v in values])
        variants = tuple(
            Variant(",".join(f"{k}={v}" for k, v in combo), dict(combo)) for combo in itertools.product(*axes)
        )
    elif isinstance(raw, list):
        variants_list = []
        for i, item in enumerate(raw):
            key = f"variants[{i}]"
            item = r.keys(item, key, ("name", "params", "algorithms"))
            if "name" not in item:
                raise r.fail(key, "needs a name")
            vname = r.string(item["name"], f"{key}.name")
            only = None
            if "algorithms" in item:
                only = r.strings(item["algorithms"], f"{key}.algorithms")
                for algo in only:
                    if algo not in algorithms:
                        raise r.fail(f"{key}.algorithms", f"{algo!r} is not one of the sweep's algorithms "
                                     f"({', '.join(algorithms)})")
            variants_list.append(Variant(vname, dict(r.mapping(item.get("params") or {}, f"{key}.params")), only))
        variants = tuple(variants_list)
    else:
        raise r.fail("variants", f"must be a mapping (param: [values]) or a list of named variants, not {_kind(raw)}")
    names = [v.name for v in variants]
    for v in variants:
        if not SAFE_NAME.fullmatch(v.name):
            raise r.fail("variants", f"variant name {v.name!r} must use only letters, digits and _ . = , + -")
    if len(set(names)) != len(names):
        raise r.fail("variants", "two variants have the same name")
    return variants


def _read_budget(r: _Reader, key: str, values: dict[str, Any]) -> Budget:
    def patterns(name: str) -> dict[str, float]:
        table = r.mapping(values.get(name) or {}, f"{key}.{name}")
        return {p: r.number(f, f"{key}.{name}.{p}", 0) for p, f in table.items()}

    return Budget(
        steps=r.integer(values.get("steps"), f"{key}.steps", 1),
        eval_every=r.integer(values.get("eval_every"), f"{key}.eval_every", 1),
        eval_episodes=r.integer(values.get("eval_episodes"), f"{key}.eval_episodes", 1),
        checkpoint_every=r.integer(values.get("checkpoint_every"), f"{key}.checkpoint_every", 1),
        scale=patterns("scale"), cap=patterns("cap"), note=r.string(values.get("note", ""), f"{key}.note"),
    )


# ---------------------------------------------------------------------- the grid
def effective_budget(sweep: Sweep, budget: str, steps: int | None = None) -> Budget:
    if budget not in sweep.budgets:
        raise SweepError(f"sweep {sweep.name}: unknown budget {budget!r}.{suggest(budget, list(sweep.budgets))}")
    b = sweep.budgets[budget]
    if steps is not None:
        if steps < 1:
            raise SweepError(f"--steps must be at least 1, got {steps}")
        b = replace(b, steps=steps, note=f"{b.note} (--steps {steps})".strip())
    return b


def builtin_budget(name: str, steps: int | None = None) -> Budget:
    """One of ``DEFAULT_BUDGETS`` (for commands without a sweep file, e.g. ``harness tune``)."""
    if name not in DEFAULT_BUDGETS:
        raise SweepError(f"unknown budget {name!r}.{suggest(name, list(DEFAULT_BUDGETS))}")
    values = DEFAULT_BUDGETS[name]
    budget = Budget(**{k: v for k, v in values.items() if k not in ("scale", "cap")},
                    scale=dict(values.get("scale", {})), cap=dict(values.get("cap", {})))
    if steps is not None:
        if steps < 1:
            raise SweepError(f"--steps must be at least 1, got {steps}")
        budget = replace(budget, steps=steps)
    return budget


def _match(patterns: dict[str, float], name: str) -> float | None:
    """The factor of the most specific pattern naming ``name`` (an exact name beats a glob)."""
    if name in patterns:
        return patterns[name]
    for pattern, value in patterns.items():
        if fnmatch.fnmatchcase(name, pattern):
            return value
    return None


def scale_params(params: Any, budget: Budget) -> dict[str, Any]:
    """The budget's ``scale`` and ``cap`` applied to a resolved config: the changed fields."""
    changed: dict[str, Any] = {}
    for name, value in to_dict(params).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        new = value
        factor = _match(budget.scale, name)
        if factor is not None:
            new = (max(1, round(new * factor)) if new > 0 else new) if isinstance(value, int) else new * factor
        cap = _match(budget.cap, name)
        if cap is not None and new > cap:
            new = int(cap) if isinstance(value, int) else cap
        if new != value:
            changed[name] = new
    return changed


def trial_id(algo: str, task: str, demos: str, variant: str, seed: int) -> str:
    demos_tag = Path(demos).stem if demos.endswith(".npz") else demos
    parts = [algo, task, demos_tag] + ([variant] if variant != "default" else []) + [f"s{seed}"]
    return re.sub(r"[^A-Za-z0-9_.=,+-]", "-", "_".join(parts))


def expand(sweep: Sweep, budget_name: str, steps: int | None = None, demos_dir: str | None = None) -> list[Trial]:
    """Every trial of the grid, each config resolved and checked (errors name the sweep file)."""
    from harness.registry import get_algo
    from harness.tune import resolve_lambda

    budget = effective_budget(sweep, budget_name, steps)
    used_patterns: set[str] = set()
    trials: list[Trial] = []
    seen: dict[str, str] = {}  # trial id → its demos
    for algo in sweep.algorithms:
        entry = get_algo(algo)
        variants = [v for v in sweep.variants if v.algorithms is None or algo in v.algorithms]
        if not variants:
            variants = [Variant("default", {})]
        demo_sets = sweep.demos if entry.cls.uses_demos else ("none",)
        for task, demos, variant, seed in itertools.product(sweep.tasks, demo_sets, variants, sweep.seeds):
            where = f"sweep file {sweep.source}: {algo} on {task}, variant {variant.name}"
            overrides = {**sweep.params.get("all", {}), **sweep.params.get(algo, {}), **variant.params}
            try:
                overrides = resolve_lambda(overrides, task, budget.steps)
                params = entry.make_config(get_task(task), overrides)
                scaled = scale_params(params, budget)
                if scaled:
                    overrides = {**overrides, **scaled}
                    entry.make_config(get_task(task), overrides)
            except HarnessError as e:
                raise SweepError(f"{where}: {e}") from None
            used_patterns.update(p for p in (*budget.scale, *budget.cap)
                                 if any(fnmatch.fnmatchcase(f, p) for f in to_dict(params)))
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
                device="cuda" if sweep.resources.gpu > 0 else "cpu", precision=sweep.precision,
            )
            trials.append(Trial(tid, algo, task, demos, seed, variant.name, _plain(overrides), run))
    unused = [p for p in (*budget.scale, *budget.cap) if p not in used_patterns]
    if unused:
        raise SweepError(f"sweep file {sweep.source}: budgets.{budget_name}: {unused[0]!r} names no "
                         f"parameter of {', '.join(sweep.algorithms)}")
    return trials


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def parse_only(texts: list[str]) -> dict[str, set[str]]:
    """``["task=Hopper-v5,algo=asilfd|redq"]`` → {"task": {...}, "algo": {...}}: a trial is kept
    when it matches every key, and a key when it matches one of its values."""
    keys = ("algo", "task", "demos", "seed", "variant", "trial")
    out: dict[str, set[str]] = {}
    for text in texts:
        for pair in filter(None, (p.strip() for p in text.split(","))):
            key, sep, value = pair.partition("=")
            key = key.strip()
            if not sep or not value:
                raise SweepError(f"--only {pair!r} is not of the form key=value (keys: {', '.join(keys)})")
            if key not in keys:
                raise SweepError(f"--only: unknown key {key!r}.{suggest(key, list(keys))}")
            out.setdefault(key, set()).update(v.strip() for v in value.split("|"))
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


# ---------------------------------------------------------------------- the command
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help=f"a sweep in sweeps/ ({', '.join(available_sweeps())}) or a sweep file path")
    parser.add_argument("--budget", help="smoke | short | paper, or one the sweep file defines "
                        "(default: the file's `budget`, else paper)")
    parser.add_argument("--steps", type=int, help="online steps per trial, instead of the budget's")
    parser.add_argument("--only", action="append", default=[], metavar="KEY=VALUE,...",
                        help="run a subset: algo=, task=, demos=, seed=, variant=, trial= (a|b for either)")
    parser.add_argument("--address", help="an existing Ray cluster (default: start Ray in this process)")
    parser.add_argument("--max-concurrent", type=int, metavar="K", help="at most K trials at a time")
    parser.add_argument("--storage", default="results",
                        help="results root (a path every Ray node can reach, or file:// URI); the sweep "
                             "writes <storage>/<name>/ (default: results)")
    parser.add_argument("--resume", action="store_true",
                        help="continue an interrupted sweep: unfinished trials from their checkpoints")
    parser.add_argument("--demos-dir", help="directory of demo sets (default $HARNESS_DEMOS_DIR, else the user cache)")
    parser.add_argument("--no-fetch", action="store_true", help="never download a missing demo set")
    parser.add_argument("--max-failures", type=int, default=2,
                        help="retries of a crashing trial, each from its last checkpoint (default 2)")
    parser.add_argument("--no-tracking", action="store_true", help="no MLflow runs")
    parser.add_argument("--refresh", type=float, default=10.0, metavar="SECONDS",
                        help="seconds between progress tables (default 10)")


def main(args: argparse.Namespace) -> int:
    from harness.sweep_driver import SweepOptions, run_sweep

    options = SweepOptions(
        budget=args.budget, steps=args.steps, only=parse_only(args.only), address=args.address,
        max_concurrent=args.max_concurrent, storage=args.storage, resume=args.resume,
        demos_dir=args.demos_dir, fetch=not args.no_fetch, max_failures=args.max_failures,
        tracking=not args.no_tracking, refresh=args.refresh,
    )
    try:
        return run_sweep(args.name, options).exit_code
    except KeyboardInterrupt:
        print(f"\ninterrupted; continue with: harness sweep {args.name} --resume --storage {args.storage}",
              file=sys.stderr)
        return 130

"""The sweep-file schema: reading a sweep file into a ``Sweep``, every error naming file and key.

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
      asilfd: {lambda: tuned}       # the λ schedule of `harness tune lambda` (`tuned: SPACE`: any space's)
    variants:                       # named override sets; one shorthand key → one variant a value:
      ratio: [0, 0.25, 0.5, 0.75]   #   ratio=0, ratio=0.25, ... (several keys: their product)
    # or explicitly:  variants: [{name: no_constraint, params: {constraint: false},
    #                             algorithms: [asilfd]}]
    budget: paper                   # default of --budget
    budgets:                        # change the built-in budgets (below) key by key, or add one
      smoke: {steps: 2000}
    resources: {cpu: 1, gpu: 0}     # per trial; torch uses `cpu` threads
    precision: auto                 # of the updates: auto, fp32 or bf16 (harness run --precision)
    compile: false                  # torch.compile the critic loss (harness run --compile)
    max_trials: 2000                # a larger grid is refused unless raised here

Budgets set the run length, the evaluation cadence and how a reduced budget shrinks the
parameters that are themselves budgets: ``scale`` multiplies the resolved value of every
parameter whose name matches a pattern (``*_steps``: start, behaviour-cloning and pre-training
steps), ``cap`` bounds one (``utd`` of UTD-heavy variants). Networks and every other
hyperparameter are the method's own. Overrides resolve in this order, later winning: the
algorithm's defaults and per-task defaults, ``params.all``, ``params.<algo>``, the variant, then
the budget's ``scale`` and ``cap``.

Budgets: ``budgets.py``. The grid of trials a sweep expands to: ``grid.py``. Running a sweep
(Ray Tune, tracking, resume): ``driver.py``.
"""

from __future__ import annotations

import importlib.resources
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from algorithms.precision import PRECISION_CHOICES
from harness.core.errors import ConfigError, HarnessError, shown, suggest
from harness.core.tasks import PAPER_SEEDS, get_task
from harness.sweep.budgets import DEFAULT_BUDGETS, Budget
from harness.sweep.errors import SweepError
from harness.trial.config import read_yaml
from harness.trial.registry import ALGORITHMS

MAX_TRIALS = 2000
"""the default cap on a sweep's grid (the paper's full grid: 6 methods × 4 tasks × 3 demo sets ×
5 seeds = 360 trials at most); expanding resolves every trial's config, so a grid of millions
would take minutes before its first message"""
SAFE_NAME = re.compile(r"[A-Za-z0-9_.=,+-]+")
SHORTHAND_VALUES = (str, int, float, bool, type(None))
"""the values a shorthand variant (``variants: {param: [values]}``) may take: each names its variant"""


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
    seeds: tuple[int, ...] = PAPER_SEEDS
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    variants: tuple[Variant, ...] = ()
    budget: str = "paper"
    budgets: dict[str, Budget] = field(default_factory=dict)
    resources: Resources = Resources()
    precision: str = "auto"
    """precision of every trial's updates (``harness run --precision``); ``auto`` is resolved once,
    on the driver's machine, so every trial of a sweep runs at the same precision"""
    compile: bool = False
    """torch.compile every trial's critic loss (``harness run --compile``)"""
    description: str = ""
    max_trials: int = MAX_TRIALS
    """the most trials the grid may have (a larger grid is refused unless the file raises this)"""


# ---------------------------------------------------------------------- reading a sweep file
TOP_KEYS = ("name", "description", "algorithms", "tasks", "demos", "seeds", "params", "variants",
            "budget", "budgets", "resources", "precision", "compile", "max_trials")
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
                raise self.fail(key, f"key {shown(k)} must be a string")
        return value

    def strings(self, value: Any, key: str) -> tuple[str, ...]:
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not value:
            raise self.fail(key, f"must be a non-empty list of names, not {_kind(value)}")
        for v in value:
            if not isinstance(v, str):
                raise self.fail(key, f"{shown(v)} is not a name (a string)")
        if len(set(value)) != len(value):
            raise self.fail(key, "lists a name twice")
        return tuple(value)

    def integer(self, value: Any, key: str, minimum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, not {_kind(value)} {shown(value)}")
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be at least {minimum}, got {shown(value)}")
        return value

    def number(self, value: Any, key: str, minimum: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, not {_kind(value)} {shown(value)}")
        if not math.isfinite(value):
            raise self.fail(key, f"must be a finite number, got {value}")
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


def read_sweep_file(name_or_path: str | Path) -> Sweep:
    """The sweep file, checked key by key (``grid.load_sweep`` also resolves its whole grid)."""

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
    if not SAFE_NAME.fullmatch(name) or name.startswith("."):  # `..` would write outside --storage
        raise r.fail("name", f"{name!r} must be a plain word (letters, digits, _ . = , + -, not starting with .)")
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
    seeds_raw = data.get("seeds", list(PAPER_SEEDS))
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

    precision = r.string(data.get("precision", "auto"), "precision")
    if precision not in PRECISION_CHOICES:
        raise r.fail("precision", f"{precision!r} is not one of {', '.join(PRECISION_CHOICES)}")
    compile_losses = data.get("compile", False)
    if not isinstance(compile_losses, bool):
        raise r.fail("compile", f"must be true or false, got {shown(compile_losses)}")
    uncompilable = [a for a in algorithms if compile_losses and not ALGORITHMS[a].cls.COMPILABLE]
    if uncompilable:
        raise r.fail("compile", f"{', '.join(uncompilable)} cannot be compiled (--compile: the TD3 family); "
                     "run them in a sweep without it")
    res = r.keys(data.get("resources") or {}, "resources", ("cpu", "gpu"))
    resources = Resources(cpu=r.integer(res.get("cpu", 1), "resources.cpu", 1),
                          gpu=r.number(res.get("gpu", 0), "resources.gpu", 0))
    sweep = Sweep(name=name, source=str(path), algorithms=algorithms, tasks=tasks, demos=demos,
                  seeds=seeds, params=params, variants=variants, budget=budget, budgets=built,
                  resources=resources, description=r.string(data.get("description", ""), "description"),
                  precision=precision, compile=compile_losses,
                  max_trials=r.integer(data.get("max_trials", MAX_TRIALS), "max_trials", 1))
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
            for value in values:  # checked before a value is formatted into a variant name
                if not isinstance(value, SHORTHAND_VALUES):
                    raise r.fail(f"variants.{key}", f"{_kind(value)} cannot name a variant (a shorthand value is "
                                 "a number, a string, true/false or null); give it a named variant: "
                                 "[{name: ..., params: {...}}]")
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
            raise r.fail("variants", f"variant name {shown(v.name)} must use only letters, digits and _ . = , + -")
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

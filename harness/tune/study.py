"""The study behind ``harness tune SPACE`` (the command: ``harness/commands/tune.py``): tune a
declared set of A-SILfD parameters with Optuna (the spaces
and the tuned files: harness/tune/tuned.py).

Spaces (``SPACES``): ``lambda`` (``suggest_lambda``): the schedule (step, linear, exponential,
cosine, constant), λ₀ (log-uniform 0.05–2), and where they apply the floor λ_min (0–50% of λ₀),
the step schedule's drop ``lambda_decrement`` per interval (log-uniform 0.001–0.1; the interval
is the authors' 1000 steps scaled to the budget) and the other schedules' ``lambda_horizon``
(log-uniform, 5–100% of the budget). ``ratio``: B_e's share α of a batch, uniform in [0, 0.75]
(Figure 6's range). ``lambda+ratio``: both.

Objective: sample efficiency, the area under the normalised evaluation curve divided by its
length, i.e. the mean over evaluations of ``eval/return_mean / basic reward`` (Table 1's basic
reward of the task; evaluations are evenly spaced, so this is the AUC to within one interval).
A trial trains one run per (task, seed) of ``--task``/``--seeds`` and scores the mean of their
AUCs. With one run, the running AUC is reported to Optuna after every evaluation and the median
pruner stops a trial whose running mean falls below the median of earlier trials at the same
evaluation. With several runs, or with ``--parallel``, a trial reports only its final score and
is never pruned: a running mean over runs that finish at different times would compare unlike
things at one "step".

Why Optuna directly and not Ray Tune's OptunaSearch: TPE learns from finished trials, so a
study gains little from many trials at once; Optuna's own pruner sees each intermediate value
as it is reported; and the study lives in one SQLite file that Optuna reopens as it is.
``--parallel K`` asks the study for K trials at a time (ask/tell) and trains their runs as Ray
tasks on the same Ray as sweeps (a private local Ray, or ``--address``). ``--resume`` continues
the study: a trial that was running when the process died is *continued*, with the same
parameters, from its run directories' last checkpoints (not re-sampled), then new trials run
until ``--trials`` have finished; the sampler is seeded from ``--seed`` and the number of trials
the study already has, so a restart draws new parameters instead of replaying its first ones.
One ``harness tune`` process per study at a time: the study directory is locked before the study
is opened (a second tuner is refused, with the holder's pid, having touched nothing), and
``--resume`` refuses a file that is not an Optuna study of this space.

The best parameters go to ``tuned/<space>_<task>.yaml`` (``--out``; the directory is
``$HARNESS_TUNED_DIR`` when set; several tasks: ``<space>_<A+B>.yaml``), rewritten after every
finished trial, and the command prints the ``--set`` and sweep key that read it
(``how_to_use``): ``lambda=tuned`` for the λ space, ``tuned=<space>`` for any space, or either
with the file's path. ``resolve_tuned`` replaces that key by the file's parameters, with their
horizons and intervals rescaled from the tuning budget to the run's.

Layout: ``<storage>/tune_<space>_<task>/optuna.db`` and ``trials/<number>/`` (the run directory
of a one-run trial; ``trials/<number>/<task>_s<seed>/`` for each run of a larger one).
"""

from __future__ import annotations

import contextlib
import os
import sqlite3
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from harness.core.errors import HarnessError
from harness.core.files import atomic_write_bytes
from harness.core.locks import DirectoryLock, LockedError
from harness.core.rundir import CONFIG_FILE
from harness.core.tasks import get_task
from harness.sweep.budgets import builtin_budget, scale_params
from harness.trial.config import RunConfig, parse_overrides
from harness.trial.registry import get_algo
from harness.tune.tuned import TUNED_KEY, get_space, how_to_use, tuned_file

STUDY_DB = "optuna.db"


# ---------------------------------------------------------------------- one run
def normalised_auc(returns: list[float], basic_reward: float) -> float:
    """Mean of the normalised evaluation returns: the objective (see the module docstring)."""
    return sum(r / basic_reward for r in returns) / len(returns) if returns else 0.0


def train_run(run: RunConfig, overrides: dict[str, Any], run_dir: Path,
              on_return: Callable[[list[float]], None] | None = None) -> list[float]:
    """Train one run of a trial (or continue its directory) and return its evaluation returns;
    ``on_return`` sees the returns so far after each new evaluation."""
    from harness.trial.trainer import Trainer  # torch: only where a run trains

    returns: list[float] = []

    def on_evaluation(row: dict[str, Any]) -> None:
        returns.append(float(row["eval/return_mean"]))
        if on_return is not None:
            on_return(returns)

    if (run_dir / CONFIG_FILE).exists():
        trainer = Trainer.resume(run_dir, progress=False, on_evaluation=on_evaluation)
        returns.extend(float(r["eval/return_mean"]) for r in trainer.metrics.read())
    else:
        trainer = Trainer.create(run, overrides, run_dir, progress=False, on_evaluation=on_evaluation)
    trainer.train()
    return returns


@dataclass
class TuneOptions:
    """``harness tune``'s options (as ``SweepOptions`` are ``harness sweep``'s)."""

    task: str
    """task, e.g. Hopper-v5, or several, comma-separated: a trial trains on each"""
    space: str = "lambda"
    """what is tuned: a name of ``SPACES``"""
    trials: int = 20
    """trials to finish (completed or pruned)"""
    budget: str = "short"
    """built-in budget of each trial (smoke, short, paper)"""
    steps: int | None = None
    """steps of each trial instead of the budget's"""
    eval_every: int | None = None
    """steps between evaluations instead of the budget's"""
    eval_episodes: int | None = None
    """episodes per evaluation instead of the budget's"""
    demos: str = "expert"
    """demo set of every trial"""
    demos_dir: str | None = None
    """directory of demo sets"""
    seed: int = 10
    """seed of the sampler, and of every run unless ``seeds`` is given"""
    seeds: list[int] = field(default_factory=list)
    """seeds a trial trains each task with (empty: ``[seed]``)"""
    threads: int | None = None
    """torch threads of a run (None: all cores, or 1 with ``parallel`` > 1)"""
    parallel: int = 1
    """trials at a time; above 1 their runs are Ray tasks"""
    address: str | None = None
    """Ray cluster address for ``parallel`` (None: a private local Ray)"""
    fixed: list[str] = field(default_factory=list)
    """``KEY=VALUE`` A-SILfD parameters fixed for every trial"""
    storage: str = "results"
    """results root"""
    out: str | None = None
    """where the best parameters go (None: ``tuned_file(task, space=space)``)"""
    resume: bool = False
    """continue the study in ``storage``"""


class Tuning:
    """One study: its directory, its fixed settings, and its runs."""

    def __init__(self, options: TuneOptions):
        # The registry imports torch: `harness run --set tuned=...` reads tuned files without it.
        self.space = get_space(options.space)
        self.tasks = [get_task(name.strip()) for name in options.task.split(",")]
        if len({t.env_id for t in self.tasks}) < len(self.tasks):
            raise HarnessError(f"--task {options.task}: a task is named twice")
        self.seeds = list(options.seeds) or [options.seed]
        if len(set(self.seeds)) < len(self.seeds):
            raise HarnessError(f"--seeds {','.join(map(str, self.seeds))}: a seed is named twice")
        self.key = "+".join(t.env_id for t in self.tasks)
        for name in ("steps", "eval_every", "eval_episodes", "threads"):  # 0 is no "budget's default"
            value = getattr(options, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise HarnessError(f"--{name.replace('_', '-')} must be at least 1, got {value}")
        budget = builtin_budget(options.budget, options.steps)
        steps = budget.steps
        self.budget_name = options.budget
        threads = options.threads if options.threads is not None else 1 if options.parallel > 1 else os.cpu_count() or 1
        self.run = RunConfig(
            algo="asilfd", task=self.tasks[0].env_id, demos=options.demos,
            demos_dir=str(Path(options.demos_dir).resolve()) if options.demos_dir else None, seed=options.seed,
            steps=steps, eval_every=min(options.eval_every if options.eval_every is not None else budget.eval_every,
                                        steps),
            eval_episodes=options.eval_episodes if options.eval_episodes is not None else budget.eval_episodes,
            checkpoint_every=budget.checkpoint_every, threads=threads,
        )
        # ``auto`` resolved here, on the driver, so every trial of the study runs at one precision.
        from harness.trial.device import with_resolved_precision  # torch

        self.run = with_resolved_precision(self.run)
        fixed = parse_overrides(options.fixed)
        bad = [k for k in fixed if self.space.owns(k) or k in (TUNED_KEY, "lambda")]
        if bad:
            raise HarnessError(f"--set {bad[0]}: the {self.space.name} parameters are what is tuned")
        entry = get_algo("asilfd")
        self.fixed: dict[str, dict[str, Any]] = {}
        for task in self.tasks:
            self.fixed[task.env_id] = {**fixed, **scale_params(entry.make_config(task, fixed), budget)}
            entry.make_config(task, self.fixed[task.env_id])  # unknown or invalid --set keys fail here
        self.dir = Path(options.storage).expanduser().resolve() / f"tune_{self.space.name}_{self.key}"
        self.storage_url = f"sqlite:///{self.dir / STUDY_DB}"
        self.storage: Any = None  # the study's Optuna storage, opened by `study`
        self.lock: DirectoryLock | None = None  # the study directory's, held from `study` on
        self.out = Path(options.out) if options.out else tuned_file(self.key, space=self.space.name)
        self.settings = {"space": self.space.name, "tasks": [t.env_id for t in self.tasks], "seeds": self.seeds,
                         "demos": options.demos, "seed": options.seed, "budget": options.budget, "steps": steps,
                         "fixed": self.fixed, "precision": self.run.precision}

    def close(self) -> None:
        """Release the study: its storage's connections, then the directory's lock."""
        if self.storage is not None:
            with contextlib.suppress(Exception):
                self.storage.engine.dispose()
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    @property
    def runs(self) -> list[tuple[str, int]]:
        """A trial's (task, seed) runs."""
        return [(task.env_id, seed) for task in self.tasks for seed in self.seeds]

    def study(self, resume: bool) -> Any:
        """The study, new or (``resume``) continued. The study directory's lock is taken first and
        held until the process ends: a second tuner of the same study is refused before it has
        touched the study (its running trial, its files)."""
        import optuna

        db = self.dir / STUDY_DB
        exists = db.exists()
        if exists and not resume:
            raise HarnessError(f"{self.dir} already holds a {self.space.name} study: continue it with --resume, "
                               "or choose another --storage")
        if resume and not exists:
            raise HarnessError(f"nothing to resume: {db} does not exist")
        created = not self.dir.exists()
        self.dir.mkdir(parents=True, exist_ok=True)
        try:
            self.lock = DirectoryLock(self.dir, "study directory").acquire()
        except LockedError:
            if created:
                self.dir.rmdir()
            raise
        if resume:
            check_study_file(db, self.space.name)  # before Optuna writes its tables into another file
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        # Our own handle on the storage: its public methods map trial numbers to trial ids.
        try:
            self.storage = optuna.storages.RDBStorage(self.storage_url)
            study = optuna.create_study(
                study_name=self.space.name, storage=self.storage, direction="maximize", load_if_exists=True,
                sampler=optuna.samplers.TPESampler(seed=self.run.seed),
                pruner=optuna.pruners.MedianPruner(n_startup_trials=3, n_warmup_steps=1),
            )
            # A restarted study draws on from where it is: the seeded sampler would otherwise replay
            # its first draws, and the next trial would repeat trial 0's parameters.
            asked = len(study.get_trials(deepcopy=False))
            if asked:
                study.sampler = optuna.samplers.TPESampler(seed=sampler_seed(self.run.seed, asked))
            stored = study.user_attrs.get("settings")
        except Exception as e:  # noqa: BLE001 - SQLAlchemy's and Optuna's errors of a damaged file
            reason = (str(e).strip().splitlines() or [type(e).__name__])[0]
            raise HarnessError(f"{self.dir / STUDY_DB} is not a readable Optuna study ({reason})") from e
        if stored is None:
            study.set_user_attr("settings", self.settings)
            return study
        if "tasks" not in stored:  # a λ study of one task and one seed, from before spaces
            stored = {**stored, "space": "lambda", "tasks": [stored.get("task")], "seeds": [stored.get("seed")],
                      "fixed": {stored.get("task"): stored.get("fixed")}}
        # A resumed study keeps the precision it started with (before `auto` existed: fp32).
        self.run = replace(self.run, precision=stored.get("precision", "fp32"))
        self.settings["precision"] = self.run.precision
        stored = {**stored, "precision": self.run.precision}
        if stored != {**stored, **self.settings}:
            diff = sorted(k for k in self.settings if stored.get(k) != self.settings[k])
            raise HarnessError(f"{self.dir} was tuned with other settings ({', '.join(diff)}: "
                               f"{[stored.get(k) for k in diff]}); resume with those or use another --storage")
        return study

    def run_of(self, number: int, task: str, seed: int,
               params: dict[str, Any]) -> tuple[RunConfig, dict[str, Any], Path]:
        """The config, overrides and directory of trial ``number``'s run on (task, seed)."""
        run_dir = self.dir / "trials" / str(number)
        if len(self.runs) > 1:
            run_dir = run_dir / f"{task}_s{seed}"
        return replace(self.run, task=task, seed=seed), {**self.fixed[task], **params}, run_dir

    def score(self, returns_of: dict[tuple[str, int], list[float]]) -> float:
        """A trial's score: the mean over its runs of their normalised AUC."""
        basic = {t.env_id: t.basic_reward for t in self.tasks}
        return sum(normalised_auc(r, basic[task]) for (task, _), r in returns_of.items()) / len(returns_of)

    def objective(self, trial: Any) -> float:
        """Train one trial's runs here, one after another, and return its score."""
        import optuna

        params = self.space.suggest(trial, self.run.steps)
        trial.set_user_attr("params", params)
        reported = set(self.storage.get_trial(self.trial_id(trial.number)).intermediate_values)
        basic_reward = self.tasks[0].basic_reward

        def report(returns: list[float]) -> None:
            k = len(returns) - 1
            if k in reported:
                return  # replayed after a resume: Optuna has it
            trial.report(normalised_auc(returns, basic_reward), k)
            if trial.should_prune():
                raise optuna.TrialPruned(f"normalised AUC {normalised_auc(returns, basic_reward):.3f} "
                                         f"after {len(returns)} evaluations is below the median")

        on_return = report if len(self.runs) == 1 else None  # several runs: no pruning (module docstring)
        return self.score({(task, seed): train_run(*self.run_of(trial.number, task, seed, params), on_return)
                           for task, seed in self.runs})

    def trial_id(self, number: int) -> int:
        """The storage's id of the study's trial ``number``."""
        study_id = self.storage.get_study_id_from_name(self.space.name)
        return self.storage.get_trial_id_from_study_id_trial_number(study_id, number)

    def write_best(self, study: Any) -> Path | None:
        import optuna
        import yaml

        done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not done:
            return None
        best = max(done, key=lambda t: t.value)
        text = yaml.safe_dump({
            "space": self.space.name, "task": self.key, "tasks": [t.env_id for t in self.tasks],
            "demos": self.run.demos, "seed": self.run.seed, "seeds": self.seeds,
            "budget": self.budget_name, "steps": self.run.steps,
            "objective": "mean over (task, seed) runs of the mean normalised evaluation return (AUC / steps)",
            "best_value": float(best.value),
            "best_trial": best.number, "finished_trials": len(done), "study": self.storage_url,
            "written": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "params": best.user_attrs["params"],
        }, sort_keys=False)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.out, text.encode())
        return self.out


OPTUNA_TABLES = {"studies", "trials", "version_info"}
"""tables every Optuna RDB storage has"""


def check_study_file(path: Path, study_name: str) -> None:
    """Refuse (before Optuna opens it, which would write its tables into any SQLite file) a file
    that is empty, not SQLite, SQLite of another program, or an Optuna storage without this
    study."""
    what = f"{path} is not a {study_name} study of `harness tune`"
    if path.stat().st_size == 0:
        raise HarnessError(f"{what}: it is empty; move it away, or start the study in another --storage")
    try:
        with contextlib.closing(sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)) as db:
            tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            names = ({row[0] for row in db.execute("SELECT study_name FROM studies")}
                     if tables >= OPTUNA_TABLES else set())
    except sqlite3.Error as e:
        raise HarnessError(f"{path} is not a readable Optuna study ({e})") from e
    if not tables >= OPTUNA_TABLES:
        shown_tables = ", ".join(sorted(tables)[:5]) or "none"
        raise HarnessError(f"{what}: it is an SQLite database of something else (tables: {shown_tables}); "
                           "nothing was changed")
    if study_name not in names:
        raise HarnessError(f"{what}: it holds no study named {study_name!r} "
                           f"({', '.join(sorted(names)[:5]) or 'no study'}); nothing was changed")


def sampler_seed(seed: int, asked: int) -> int:
    """The sampler's seed for a study that has ``asked`` trials: ``seed`` itself for a new
    study, else a seed of its own for each restart point (never the first draws again)."""
    return seed if asked == 0 else int(np.random.SeedSequence([seed, asked]).generate_state(1)[0])


def _short(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())


def tune(options: TuneOptions) -> int:
    tuning = Tuning(options)
    try:
        return _tune(tuning, options)
    finally:
        tuning.close()


def _tune(tuning: Tuning, options: TuneOptions) -> int:
    import optuna
    from optuna.trial import TrialState

    study = tuning.study(options.resume)
    finished = (TrialState.COMPLETE, TrialState.PRUNED)
    runs = len(tuning.runs)
    print(f"tuning {tuning.space.name} on {tuning.key}: study {tuning.storage_url}, {runs} run(s) of "
          f"{tuning.run.steps} steps a trial (budget {tuning.budget_name})", file=sys.stderr)

    def told(trial: optuna.Trial, value: float) -> None:
        study.tell(trial, value)
        print(f"  trial {trial.number}: {value:.4f} {_short(trial.user_attrs['params'])}", file=sys.stderr)
        tuning.write_best(study)

    def run_one(trial: optuna.Trial, resumed: bool) -> None:
        print(f"  trial {trial.number}: {'continuing' if resumed else 'starting'}", file=sys.stderr)
        try:
            value = tuning.objective(trial)
        except optuna.TrialPruned as e:
            study.tell(trial, state=TrialState.PRUNED)
            print(f"  trial {trial.number}: pruned ({e})", file=sys.stderr)
            return
        except KeyboardInterrupt:
            raise
        except Exception:
            study.tell(trial, state=TrialState.FAIL)
            raise
        told(trial, value)

    try:
        # A trial that was running when the last process died continues from its checkpoints.
        resumed = [optuna.Trial(study, tuning.trial_id(frozen.number))
                   for frozen in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))]
        if options.parallel > 1:
            run_parallel(tuning, study, resumed, options, told)
        else:
            for trial in resumed:
                run_one(trial, resumed=True)
            while len(study.get_trials(deepcopy=False, states=finished)) < options.trials:
                run_one(study.ask(), resumed=False)
    except KeyboardInterrupt as e:  # a trial's Trainer saved its run first (trainer.Interrupted)
        saved = f"{e.saved()}; " if hasattr(e, "saved") else ""
        print(f"\n{saved}interrupted; continue with: harness tune {tuning.space.name} --task {options.task} "
              f"--resume --storage {options.storage} (and the same options)", file=sys.stderr)
        return getattr(e, "exit_code", 130)
    path = tuning.write_best(study)
    if path is None:
        print("no trial finished unpruned: nothing to write", file=sys.stderr)
        return 1
    best = study.best_trial
    print(f"best: trial {best.number}, {best.value:.4f}: {_short(best.user_attrs['params'])}\n"
          f"written to {path}: {how_to_use(path, tuning.key, tuning.space.name)}")
    return 0


def run_parallel(tuning: Tuning, study: Any, resumed: list[Any], options: TuneOptions,
                 told: Callable[[Any, float], None]) -> None:
    """Run ``resumed`` (trials that were running when the last process died: their run
    directories continue) and then new trials until ``options.trials`` have finished. K trials at
    a time (ask/tell), each (task, seed) run a Ray task with ``threads`` CPUs; trials report only
    their final score (no pruning, module docstring)."""
    import ray
    from optuna.trial import TrialState

    from harness.sweep.driver import SweepOptions, start_ray  # Ray: only with --parallel

    started_here = start_ray(SweepOptions(address=options.address), tuning.run.threads)
    remote_run = ray.remote(num_cpus=tuning.run.threads)(train_run)
    in_flight: dict[int, tuple[Any, dict[Any, tuple[str, int]]]] = {}  # trial number → (trial, {ref: run})
    queue = list(resumed)

    def finished() -> int:
        return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED)))

    try:
        while True:
            while len(in_flight) < options.parallel and (queue or finished() + len(in_flight) < options.trials):
                resuming = bool(queue)
                trial = queue.pop(0) if queue else study.ask()
                params = tuning.space.suggest(trial, tuning.run.steps)  # a resumed trial gets its own back
                trial.set_user_attr("params", params)
                refs = {remote_run.remote(*tuning.run_of(trial.number, task, seed, params)): (task, seed)
                        for task, seed in tuning.runs}
                in_flight[trial.number] = (trial, refs)
                print(f"  trial {trial.number}: {'continuing' if resuming else 'starting'} on Ray", file=sys.stderr)
            if not in_flight:
                return
            ray.wait([ref for _, refs in in_flight.values() for ref in refs], num_returns=1)
            for number, (trial, refs) in list(in_flight.items()):
                if len(ray.wait(list(refs), num_returns=len(refs), timeout=0)[0]) < len(refs):
                    continue
                del in_flight[number]
                try:
                    returns = {run: ray.get(ref) for ref, run in refs.items()}
                except ray.exceptions.RayTaskError as e:
                    study.tell(trial, state=TrialState.FAIL)
                    lines = str(e.cause if e.cause is not None else e).strip().splitlines()
                    raise HarnessError(f"trial {number} failed: {lines[-1] if lines else type(e).__name__}") from e
                told(trial, tuning.score(returns))
    finally:
        if started_here:
            ray.shutdown()

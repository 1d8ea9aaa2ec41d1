"""``harness tune lambda``: tune A-SILfD's λ schedule for one task with Optuna.

Search space (``suggest_lambda``): the schedule (step, linear, exponential, cosine, constant),
λ₀ (log-uniform 0.05–2), and where they apply the floor λ_min (0–50% of λ₀), the step
schedule's drop ``lambda_decrement`` per interval (log-uniform 0.001–0.1; the interval is the
authors' 1000 steps scaled to the budget) and the other schedules' ``lambda_horizon``
(log-uniform, 5–100% of the budget).

Objective: sample efficiency, the area under the normalised evaluation curve divided by its
length, i.e. the mean over evaluations of ``eval/return_mean / basic reward`` (Table 1's basic
reward of the task; evaluations are evenly spaced, so this is the AUC to within one interval).
After every evaluation the running mean is reported to Optuna, and the median pruner stops a
trial whose running mean falls below the median of earlier trials at the same evaluation.

Why Optuna directly and not Ray Tune's OptunaSearch: the trials of one study are sequential
anyway (TPE learns from the finished ones) and each already uses every core through torch
threads; Optuna's own pruner sees each intermediate value as it is reported; and the study
lives in one SQLite file that Optuna reopens as it is. ``--resume`` continues the study: a
trial that was running when the process died is *continued*, with the same parameters, from
its run directory's last checkpoint (not re-sampled), then new trials run until ``--trials``
have finished. One ``harness tune`` process per study at a time.

The best parameters go to ``tuned/lambda_<task>.yaml`` (``--out``; the directory is
``$HARNESS_TUNED_DIR`` when set), rewritten after every finished trial. ``harness run --set
lambda=tuned`` and a sweep's ``params: {asilfd: {lambda: tuned}}`` read it (``resolve_lambda``),
with its horizons and intervals rescaled from the tuning budget to the run's.

Layout: ``<storage>/tune_lambda_<task>/optuna.db`` and ``trials/<number>/`` (run directories).
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from algorithms.schedules import SCHEDULES
from harness import validate
from harness.config import RunConfig, parse_overrides, read_yaml
from harness.errors import ConfigError, HarnessError
from harness.files import atomic_write_bytes
from harness.rundir import CONFIG_FILE
from harness.sweep.budgets import builtin_budget, scale_params
from harness.tasks import PAPER_STEPS, get_task

TUNED_DIR_ENV = "HARNESS_TUNED_DIR"
TIME_KEYS = ("lambda_interval", "lambda_horizon")
"""tuned parameters measured in environment steps: rescaled to the run's budget"""
AUTHORS_INTERVAL = 1000  # the step schedule's interval in the authors' code, at PAPER_STEPS
STUDY_DB = "optuna.db"
STUDY_NAME = "lambda"


# ---------------------------------------------------------------------- `lambda: tuned`
def tuned_dir() -> Path:
    return Path(os.environ.get(TUNED_DIR_ENV, "tuned"))


def tuned_file(task: str, directory: Path | None = None) -> Path:
    return (directory or tuned_dir()) / f"lambda_{task}.yaml"


def resolve_lambda(overrides: dict[str, Any], task: str, steps: int) -> dict[str, Any]:
    """Replace ``lambda: tuned`` (or ``lambda: FILE.yaml``) in ``overrides`` by the tuned λ
    parameters for ``task``, their step counts rescaled to ``steps``. Parameters given beside
    it win over the tuned ones."""
    if "lambda" not in overrides:
        return overrides
    spec = overrides["lambda"]
    rest = {k: v for k, v in overrides.items() if k != "lambda"}
    if spec == "tuned":
        path = tuned_file(task)
    elif isinstance(spec, str) and spec.endswith((".yaml", ".yml")):
        path = Path(spec)
    else:
        raise ConfigError(f"lambda: {spec!r} is neither 'tuned' nor the YAML file of `harness tune lambda`")
    if not path.is_file():
        raise ConfigError(f"lambda: {spec}: {path} does not exist; run `harness tune lambda --task {task}` "
                          f"first (or set ${TUNED_DIR_ENV} to the directory of its file)")
    data = read_yaml(path)
    params, tuned_steps = data.get("params"), data.get("steps")
    if not isinstance(params, dict) or not isinstance(tuned_steps, int) or tuned_steps < 1:
        raise ConfigError(f"lambda: {path} is not a file of `harness tune lambda` (it needs params and steps)")
    if data.get("task") != task:
        raise ConfigError(f"lambda: {path} was tuned for {data.get('task')}, not {task}")
    unknown = [k for k in params if not k.startswith("lambda_") and k != "lambda0"]
    if unknown:
        raise ConfigError(f"lambda: {path}: {unknown[0]!r} is not a λ parameter")
    resolved = dict(params)
    for key in TIME_KEYS:
        if key in resolved:
            steps_of = validate.integer(resolved[key], f"lambda: {path}: {key}", low=1)
            resolved[key] = max(1, round(steps_of * steps / tuned_steps))
    return {**resolved, **rest}


# ---------------------------------------------------------------------- the search
def suggest_lambda(trial: Any, steps: int) -> dict[str, Any]:
    """One point of the search space, as A-SILfD parameters."""
    schedule = trial.suggest_categorical("lambda_schedule", SCHEDULES)
    lambda0 = trial.suggest_float("lambda0", 0.05, 2.0, log=True)
    params: dict[str, Any] = {"lambda_schedule": schedule, "lambda0": lambda0}
    if schedule == "constant":
        params["lambda_min"] = 0.0
        return params
    # λ_min as a fraction of λ₀, so that every sampled floor lies below its start
    params["lambda_min"] = lambda0 * trial.suggest_float("lambda_min_fraction", 0.0, 0.5)
    if schedule == "step":
        params["lambda_decrement"] = trial.suggest_float("lambda_decrement", 1e-3, 0.1, log=True)
        params["lambda_interval"] = max(1, round(AUTHORS_INTERVAL * steps / PAPER_STEPS))
    else:
        params["lambda_horizon"] = trial.suggest_int("lambda_horizon", max(1, steps // 20), max(1, steps), log=True)
    return params


def normalised_auc(returns: list[float], basic_reward: float) -> float:
    """Mean of the normalised evaluation returns: the objective (see the module docstring)."""
    return sum(r / basic_reward for r in returns) / len(returns) if returns else 0.0


@dataclass
class TuneOptions:
    """``harness tune lambda``'s options (as ``SweepOptions`` are ``harness sweep``'s)."""

    task: str
    """task, e.g. Hopper-v5"""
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
    """seed of every trial and of the sampler"""
    threads: int | None = None
    """torch threads (None: all cores)"""
    fixed: list[str] = field(default_factory=list)
    """``KEY=VALUE`` A-SILfD parameters fixed for every trial"""
    storage: str = "results"
    """results root"""
    out: str | None = None
    """where the best parameters go (None: ``tuned_file(task)``)"""
    resume: bool = False
    """continue the study in ``storage``"""


class Tuning:
    """One study: its directory, its fixed settings, and the trial runner."""

    def __init__(self, options: TuneOptions):
        # The registry imports torch: `harness run --set lambda=tuned` reads tuned files without it.
        from harness.registry import get_algo

        self.task = get_task(options.task)
        budget = builtin_budget(options.budget, options.steps)
        steps = budget.steps
        self.budget_name = options.budget
        self.run = RunConfig(
            algo="asilfd", task=self.task.env_id, demos=options.demos,
            demos_dir=str(Path(options.demos_dir).resolve()) if options.demos_dir else None, seed=options.seed,
            steps=steps, eval_every=min(options.eval_every or budget.eval_every, steps),
            eval_episodes=options.eval_episodes or budget.eval_episodes,
            checkpoint_every=budget.checkpoint_every, threads=options.threads or os.cpu_count() or 1,
        )
        fixed = parse_overrides(options.fixed)
        bad = [k for k in fixed if k.startswith("lambda")]
        if bad:
            raise HarnessError(f"--set {bad[0]}: the λ parameters are what is tuned")
        entry = get_algo("asilfd")
        self.fixed = {**fixed, **scale_params(entry.make_config(self.task, fixed), budget)}
        entry.make_config(self.task, self.fixed)  # unknown or invalid --set keys fail here
        self.dir = Path(options.storage).expanduser().resolve() / f"tune_lambda_{self.task.env_id}"
        self.storage_url = f"sqlite:///{self.dir / STUDY_DB}"
        self.storage: Any = None  # the study's Optuna storage, opened by `study`
        self.out = Path(options.out) if options.out else tuned_file(self.task.env_id)
        self.settings = {"task": self.task.env_id, "demos": options.demos, "seed": options.seed,
                         "budget": options.budget, "steps": steps, "fixed": self.fixed}

    def study(self, resume: bool) -> Any:
        import optuna

        exists = (self.dir / STUDY_DB).exists()
        if exists and not resume:
            raise HarnessError(f"{self.dir} already holds a λ study: continue it with --resume, "
                               "or choose another --storage")
        if resume and not exists:
            raise HarnessError(f"nothing to resume: {self.dir / STUDY_DB} does not exist")
        self.dir.mkdir(parents=True, exist_ok=True)
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        # Our own handle on the storage: its public methods map trial numbers to trial ids.
        try:
            self.storage = optuna.storages.RDBStorage(self.storage_url)
            study = optuna.create_study(
                study_name=STUDY_NAME, storage=self.storage, direction="maximize", load_if_exists=True,
                sampler=optuna.samplers.TPESampler(seed=self.run.seed),
                pruner=optuna.pruners.MedianPruner(n_startup_trials=3, n_warmup_steps=1),
            )
            stored = study.user_attrs.get("settings")
        except Exception as e:  # noqa: BLE001 - SQLAlchemy's and Optuna's errors of a damaged file
            reason = (str(e).strip().splitlines() or [type(e).__name__])[0]
            raise HarnessError(f"{self.dir / STUDY_DB} is not a readable Optuna study ({reason})") from e
        if stored is None:
            study.set_user_attr("settings", self.settings)
        elif stored != self.settings:
            diff = sorted(k for k in self.settings if stored.get(k) != self.settings[k])
            raise HarnessError(f"{self.dir} was tuned with other settings ({', '.join(diff)}: "
                               f"{[stored.get(k) for k in diff]}); resume with those or use another --storage")
        return study

    def objective(self, trial: Any) -> float:
        """Train one trial (or continue its run directory) and return its normalised AUC."""
        import optuna

        from harness.trainer import Trainer  # torch: only when a trial trains

        params = suggest_lambda(trial, self.run.steps)
        trial.set_user_attr("params", params)
        run_dir = self.dir / "trials" / str(trial.number)
        reported = set(self.storage.get_trial(self.trial_id(trial.number)).intermediate_values)
        returns: list[float] = []

        def on_evaluation(row: dict[str, Any]) -> None:
            returns.append(float(row["eval/return_mean"]))
            k = len(returns) - 1
            if k in reported:
                return  # replayed after a resume: Optuna has it
            trial.report(normalised_auc(returns, self.task.basic_reward), k)
            if trial.should_prune():
                raise optuna.TrialPruned(f"normalised AUC {normalised_auc(returns, self.task.basic_reward):.3f} "
                                         f"after {len(returns)} evaluations is below the median")

        if (run_dir / CONFIG_FILE).exists():
            trainer = Trainer.resume(run_dir, progress=False, on_evaluation=on_evaluation)
            returns.extend(float(r["eval/return_mean"]) for r in trainer.metrics.read())
        else:
            trainer = Trainer.create(self.run, {**self.fixed, **params}, run_dir, progress=False,
                                     on_evaluation=on_evaluation)
        trainer.train()
        return normalised_auc(returns, self.task.basic_reward)

    def trial_id(self, number: int) -> int:
        """The storage's id of the study's trial ``number``."""
        study_id = self.storage.get_study_id_from_name(STUDY_NAME)
        return self.storage.get_trial_id_from_study_id_trial_number(study_id, number)

    def write_best(self, study: Any) -> Path | None:
        import optuna
        import yaml

        done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not done:
            return None
        best = max(done, key=lambda t: t.value)
        text = yaml.safe_dump({
            "task": self.task.env_id, "demos": self.run.demos, "seed": self.run.seed,
            "budget": self.budget_name, "steps": self.run.steps,
            "objective": "mean normalised evaluation return (AUC / steps)", "best_value": float(best.value),
            "best_trial": best.number, "finished_trials": len(done), "study": self.storage_url,
            "written": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "params": best.user_attrs["params"],
        }, sort_keys=False)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.out, text.encode())
        return self.out


def _short(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())


def tune_lambda(options: TuneOptions) -> int:
    import optuna
    from optuna.trial import TrialState

    tuning = Tuning(options)
    study = tuning.study(options.resume)
    finished = (TrialState.COMPLETE, TrialState.PRUNED)
    print(f"tuning λ on {tuning.task.env_id}: study {tuning.storage_url}, {tuning.run.steps} steps a trial "
          f"(budget {tuning.budget_name})", file=sys.stderr)

    def run_one(trial: optuna.Trial, resumed: bool) -> None:
        what = "continuing" if resumed else "starting"
        print(f"  trial {trial.number}: {what}", file=sys.stderr)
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
        study.tell(trial, value)
        print(f"  trial {trial.number}: {value:.4f} {_short(trial.user_attrs['params'])}", file=sys.stderr)
        tuning.write_best(study)

    try:
        # A trial that was running when the last process died continues from its checkpoint.
        for frozen in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            run_one(optuna.Trial(study, tuning.trial_id(frozen.number)), resumed=True)
        while len(study.get_trials(deepcopy=False, states=finished)) < options.trials:
            run_one(study.ask(), resumed=False)
    except KeyboardInterrupt:
        print(f"\ninterrupted; continue with: harness tune lambda --task {tuning.task.env_id} --resume "
              f"--storage {options.storage} (and the same options)", file=sys.stderr)
        return 130
    path = tuning.write_best(study)
    if path is None:
        print("no trial finished unpruned: nothing to write", file=sys.stderr)
        return 1
    best = study.best_trial
    print(f"best: trial {best.number}, {best.value:.4f}: {_short(best.user_attrs['params'])}\n"
          f"written to {path}: {how_to_use(path, tuning.task.env_id)}")
    return 0


def how_to_use(path: Path, task: str) -> str:
    """The exact option and sweep key that read a tuned file (``lambda=tuned`` finds only the
    default location; any other ``--out`` is named by its path)."""
    spec = "tuned" if Path(path).resolve() == tuned_file(task).resolve() else str(path)
    return (f"use it with `harness run --task {task} --set lambda={spec}` "
            f"or a sweep's `params: {{asilfd: {{lambda: {spec}}}}}`")


# ---------------------------------------------------------------------- the command
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", choices=["lambda"], help="what to tune (the λ schedule of A-SILfD)")
    parser.add_argument("--task", required=True, help="task, e.g. Hopper-v5")
    parser.add_argument("--trials", type=int, default=20, help="trials to finish (completed or pruned; default 20)")
    parser.add_argument("--budget", default="short", help="budget of each trial: smoke | short | paper (default short)")
    parser.add_argument("--steps", type=int, help="steps of each trial instead of the budget's")
    parser.add_argument("--eval-every", type=int, help="steps between evaluations instead of the budget's")
    parser.add_argument("--eval-episodes", type=int, help="episodes per evaluation instead of the budget's")
    parser.add_argument("--demos", default="expert", help="demo set (default expert)")
    parser.add_argument("--demos-dir", help="directory of demo sets")
    parser.add_argument("--seed", type=int, default=10, help="seed of every trial and of the sampler (default 10)")
    parser.add_argument("--threads", type=int, help="torch threads (default: all cores)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a fixed A-SILfD parameter for every trial, repeatable")
    parser.add_argument("--storage", default="results", help="results root (default: results)")
    parser.add_argument("--out", help=f"where the best parameters go (default ${TUNED_DIR_ENV} or tuned/, "
                        "lambda_<task>.yaml)")
    parser.add_argument("--resume", action="store_true", help="continue the study in --storage")


def main(args: argparse.Namespace) -> int:
    if args.trials < 1:
        raise HarnessError(f"--trials must be at least 1, got {args.trials}")
    options = TuneOptions(
        task=args.task, trials=args.trials, budget=args.budget, steps=args.steps, eval_every=args.eval_every,
        eval_episodes=args.eval_episodes, demos=args.demos, demos_dir=args.demos_dir, seed=args.seed,
        threads=args.threads, fixed=args.set, storage=args.storage, out=args.out, resume=args.resume,
    )
    return tune_lambda(options)

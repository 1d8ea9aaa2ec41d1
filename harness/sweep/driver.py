"""Running a sweep on Ray Tune: the sweep directory, resume, tracking and the summary.

``run_sweep(name, options)`` is ``harness sweep``. It writes (docs/results.md)::

    <storage>/<sweep>/sweep.json           what ran, on what, for how long, and each trial's status
    <storage>/<sweep>/trials/<trial id>/   a run directory per trial, plus trial.json
    <storage>/<sweep>/mlflow.db            MLflow's store (with mlartifacts/ for its artifacts)
    <storage>/<sweep>/ray/launch-<time>/   Ray Tune's own experiment state, one per launch

Resume works from the run directories, not from Tune's pickled experiment state: a launch
with ``--resume`` reads ``sweep.json``, skips every trial whose ``status.json`` says finished,
and starts a fresh Tune experiment over the others, each of which resumes its own run
directory from its last checkpoint. That survives a killed driver, a rebooted machine, a
changed cluster or Ray version, and never unpickles anything. Within a launch, a crashing
trial is retried by ``FailureConfig(max_failures)`` and likewise resumes its run directory; one
that keeps failing is reported with its error while the others finish.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import importlib.resources
import json
import logging
import os
import platform
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import ray
from ray import tune
from ray.tune.execution.placement_groups import resource_dict_to_pg_factory

from algorithms.base import Demonstrations
from algorithms.precision import emulated_bf16_warning
from harness.core.errors import HarnessError
from harness.core.files import atomic_write_bytes
from harness.core.locks import locked
from harness.core.rundir import SWEEP_FILE, is_finished, read_status, trial_dir
from harness.core.tasks import get_task
from harness.demos import ensure_demos
from harness.sweep import stop
from harness.sweep.errors import SweepError
from harness.sweep.grid import Trial, effective_budget, expand, load_sweep, select
from harness.sweep.progress import ProgressView
from harness.sweep.state import read_state
from harness.sweep.stop import stop_on_signals
from harness.sweep.tracking import end_sweep_run, first_line, git_commit, start_sweep_run, ui_command, warn
from harness.sweep.worker import demos_key, run_trial, trial_memory, tune_trial_id

RAY_DIR = "ray"
OBJECT_STORE_BYTES = 200 * 1024**2  # only the demo arrays pass through Ray's object store (~0.5 MB a set)
PACKAGES = ("torch", "numpy", "gymnasium", "mujoco", "ray", "mlflow", "optuna")


@dataclass
class SweepOptions:
    budget: str | None = None
    """budget name (default: the stored one on --resume, else the sweep file's)"""
    steps: int | None = None
    """steps per trial instead of the budget's (on --resume: extends every trial)"""
    precision: str | None = None
    """precision of the updates instead of the sweep file's (kept on --resume; a trial started
    earlier keeps its own)"""
    only: dict[str, set[str]] = field(default_factory=dict)
    """subset filter (``grid.parse_only``)"""
    address: str | None = None
    """Ray cluster address; None starts Ray in this process (unless it is already running)"""
    max_concurrent: int | None = None
    storage: str = "results"
    resume: bool = False
    demos_dir: str | None = None
    fetch: bool = True
    """download missing demo sets of the paper before launching"""
    max_failures: int = 2
    tracking: bool = True
    refresh: float = 10.0
    """seconds between progress tables"""


@dataclass
class SweepOutcome:
    sweep_dir: Path
    finished: list[str]
    failed: dict[str, str]
    unfinished: list[str]
    interrupted: int | None = None
    """the signal that stopped the launch (``stop.py``), if one did"""

    @property
    def exit_code(self) -> int:
        """128 + the signal of a launch stopped with trials unfinished (130 SIGINT, 143 SIGTERM),
        else 1 if a trial failed, 130 if some are unfinished, 0."""
        if self.interrupted is not None and self.unfinished:
            return 128 + self.interrupted
        return 1 if self.failed else 130 if self.unfinished else 0


# ---------------------------------------------------------------------- where things go
def storage_root(storage: str) -> Path:
    """A path, or a ``file://`` URI. Trials write plain run directories, so other URIs (s3://,
    gs://) need a filesystem mount that every node sees (NFS, EFS, a FUSE-mounted bucket)."""
    if "://" in storage:
        uri = urlparse(storage)
        if uri.scheme != "file":
            raise HarnessError(
                f"--storage {storage}: {uri.scheme}:// storage is not supported: trials write plain run "
                "directories, so storage must be a filesystem every Ray node mounts (a local path on one "
                "machine; NFS, EFS or a FUSE-mounted bucket on a cluster). Point MLflow at a tracking "
                "server with $MLFLOW_TRACKING_URI."
            )
        return Path(uri.path).resolve()
    return Path(storage).expanduser().resolve()


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            out[name] = importlib.metadata.version(name)
    return out


def hardware() -> dict[str, Any]:
    info: dict[str, Any] = {"platform": platform.platform(), "machine": platform.machine(),
                            "driver_cpus": os.cpu_count()}
    try:
        if ray.is_initialized():
            resources = ray.cluster_resources()
            info.update(ray_cpus=resources.get("CPU"), ray_gpus=resources.get("GPU", 0),
                        ray_nodes=len([n for n in ray.nodes() if n.get("Alive")]))
    except Exception:  # noqa: BLE001 - hardware notes are best effort
        pass
    return info


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# ---------------------------------------------------------------------- the launch
def plan(sweep: Any, sweep_dir: Path, options: SweepOptions) -> tuple[dict[str, Any], list[Trial]]:
    """The sweep's (new or stored) ``sweep.json`` state and the selected trials."""
    state_path = sweep_dir / SWEEP_FILE
    state: dict[str, Any] = {}
    if options.resume:
        if not state_path.exists():
            raise SweepError(f"nothing to resume: {state_path} does not exist (start the sweep without --resume)")
        state = read_state(state_path)
        check_owner(state, sweep, state_path)
        if options.budget and options.budget != state["budget"]:
            raise SweepError(f"{sweep_dir} ran with --budget {state['budget']}; resume it with that budget "
                             f"or start a new sweep in another --storage")
    elif state_path.exists():
        raise SweepError(f"{sweep_dir} already holds sweep {sweep.name}: continue it with --resume, "
                         "or choose another --storage")
    budget_name = state.get("budget") or options.budget or sweep.budget
    steps = options.steps or state.get("steps_override")
    demos_dir = options.demos_dir or state.get("demos_dir")
    demos_dir = str(Path(demos_dir).expanduser().resolve()) if demos_dir else None
    only = options.only or {k: set(v) for k, v in state.get("only", {}).items()}
    precision = options.precision or state.get("precision_override")
    trials = select(expand(sweep, budget_name, steps, demos_dir, precision), only)
    if not trials:
        raise SweepError(f"--only selects no trial of sweep {sweep.name}")
    stored = {t["trial_id"]: t for t in state.get("trials", [])}
    budget = effective_budget(sweep, budget_name, steps)
    # A trial started earlier keeps the settings it started with (only its budget may grow).
    trials = [replace(t := Trial.from_dict(stored[x.trial_id]), run=replace(t.run, steps=budget.steps))
              if x.trial_id in stored else x for x in trials]
    if not state:
        state = {"name": sweep.name, "description": sweep.description, "source": sweep.source,
                 "created": _now(), "trials": []}
    state.update(
        budget=budget_name, reduced=budget.reduced(), budget_note=budget.note,
        budget_summary=budget.describe(), steps=budget.steps,
        steps_override=steps, budget_config={"eval_every": budget.eval_every, "eval_episodes": budget.eval_episodes,
                                             "checkpoint_every": budget.checkpoint_every, "scale": budget.scale,
                                             "cap": budget.cap},
        demos_dir=demos_dir, only={k: sorted(v) for k, v in only.items()}, precision_override=precision,
        resources={"cpu": sweep.resources.cpu, "gpu": sweep.resources.gpu},
    )
    return state, trials


def check_owner(state: dict[str, Any], sweep: Any, state_path: Path) -> None:
    """Refuse to resume a ``sweep.json`` another sweep wrote (another name, or another file of the
    same name): its trials would run with that sweep's settings. A state without the keys (written
    by hand, or before they were recorded) is taken as it is."""
    name, source = state.get("name"), state.get("source")
    other_name = name is not None and name != sweep.name
    other_source = source is not None and not same_source(str(source), sweep.source)
    if other_name or other_source:
        raise SweepError(f"cannot resume: {state_path} belongs to sweep {name!r} of {source}, not to {sweep.name!r} "
                         f"of {sweep.source}; resume it with that sweep file, or start this one in another --storage")


def same_source(stored: str, current: str) -> bool:
    """Whether two sweep-file paths name one file: the same path resolved, or a shipped sweep
    (``sweeps/NAME.yaml``) seen from another checkout or install."""
    a, b = Path(stored), Path(current)
    with contextlib.suppress(OSError, RuntimeError):
        if a.resolve() == b.resolve():
            return True
    shipped = Path(str(importlib.resources.files("sweeps")))
    with contextlib.suppress(OSError, RuntimeError):
        return a.name == b.name and a.parent.name == shipped.name and b.resolve().parent == shipped.resolve()
    return False


def emulated_bf16_note(trials: list[Trial]) -> str | None:
    """A warning when trials would run bf16 updates on the driver's CPU, which emulates them (a
    cluster's nodes may differ: the driver can only judge its own)."""
    warning = emulated_bf16_warning("bf16", "cpu")  # this CPU's flags, read once
    slow = [t for t in trials if (t.run.precision, t.run.device) == ("bf16", "cpu")]
    if warning is None or not slow:
        return None
    return (f"{len(slow)} of {len(trials)} trials run {warning} (judged on the driver's CPU; a trial started earlier "
            "keeps its precision)")


def sweep_status(state: dict[str, Any], failed: bool) -> str:
    """How the whole sweep stands after a launch: every stored trial (selected or not) finished,
    else failed when a trial of this launch failed, else unfinished."""
    if all(e.get("status") == "finished" for e in state["trials"]):
        return "finished"
    return "failed" if failed else "unfinished"


def _write_state(sweep_dir: Path, state: dict[str, Any]) -> None:
    sweep_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(sweep_dir / SWEEP_FILE, json.dumps(state, indent=1, default=str).encode())


def _merge_trials(state: dict[str, Any], trials: list[Trial], statuses: dict[str, dict[str, Any]]) -> None:
    by_id = {t["trial_id"]: t for t in state["trials"]}
    for trial in trials:
        entry = by_id.setdefault(trial.trial_id, {})
        entry.update(trial.meta(state["name"], state["budget"]))
        entry["run"] = trial.to_dict()["run"]
        entry.update(statuses.get(trial.trial_id, {}))
    state["trials"] = list(by_id.values())


def prepare_demos(trials: list[Trial], options: SweepOptions) -> dict[str, Demonstrations]:
    """Every demo set the trials need, present (fetched if allowed) and loaded here, on the
    driver: the trials get the arrays through Ray (``worker.run_trial``)."""
    sets: dict[str, Demonstrations] = {}
    for trial in sorted((t for t in trials if t.demos != "none"), key=lambda t: t.trial_id):
        key = demos_key(trial)
        if key not in sets:
            demos_dir = Path(trial.run.demos_dir) if trial.run.demos_dir else None
            sets[key] = ensure_demos(trial.demos, get_task(trial.task), demos_dir, fetch=options.fetch)
    return sets


CONNECT_SECONDS = 30
"""how long ``--address`` may take to answer before the sweep gives up"""


def start_ray(options: SweepOptions, trial_cpus: int, trial_gpus: float = 0) -> bool:
    """Connect to ``--address``, or start Ray here. False when Ray was already running (tests).
    Fails in one line, within about ``CONNECT_SECONDS``, where the cluster cannot be reached, and
    where the local machine lacks the CPUs or GPUs one trial needs (Ray would wait for them forever)."""
    if ray.is_initialized():
        return False
    quiet = {"logging_level": logging.WARNING, "log_to_driver": True}
    address = options.address or os.environ.get("RAY_ADDRESS")  # set by `ray job submit`
    if address:
        connect(address, quiet)
    else:  # "local": a new Ray for this process, never another user's cluster on the machine
        if trial_cpus > (os.cpu_count() or 1):
            raise SweepError(f"a trial needs {trial_cpus} CPUs (resources.cpu) but the local machine has "
                             f"{os.cpu_count()}; lower it, or run on a cluster with --address")
        ray.init(address="local", num_cpus=os.cpu_count(), include_dashboard=False,
                 object_store_memory=OBJECT_STORE_BYTES, **quiet)
        gpus = ray.cluster_resources().get("GPU", 0)
        if trial_gpus > gpus:
            ray.shutdown()
            raise SweepError(f"a trial needs {trial_gpus:g} GPU (resources.gpu) but the local machine has "
                             f"{'none' if not gpus else f'{gpus:g}'} that Ray sees; set resources.gpu to 0, or run "
                             "on a cluster with GPUs (--address)")
    return True


def connect(address: str, quiet: dict[str, Any]) -> None:
    """``ray.init(address)``, refused in one line where no cluster answers (Ray itself retries for
    minutes): a TCP probe first, which fails at once on a refused or unreachable port, then a trial
    connection in a child process under a deadline (a port that takes the connection but is no
    Ray cluster blocks inside Ray, where no signal reaches it)."""
    target = address.split("://", 1)[-1]
    if address not in ("auto", "local") and ":" in target:
        host, _, port = target.rpartition(":")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_SECONDS / 3):
                pass
        except (OSError, ValueError) as e:
            reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e) or type(e).__name__
            raise SweepError(f"--address {address}: no Ray cluster answers there ({reason}); start one with "
                             "`ray start --head`, or check the address") from None
    probe = "import logging, sys, ray; ray.init(address=sys.argv[1], logging_level=logging.ERROR); ray.shutdown()"
    try:
        trial = subprocess.run([sys.executable, "-c", probe, address], capture_output=True, text=True,
                               timeout=CONNECT_SECONDS, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise SweepError(f"--address {address}: no Ray cluster answered there within {CONNECT_SECONDS} s; start "
                         "one with `ray start --head`, or check the address") from None
    if trial.returncode != 0:
        lines = [line for line in trial.stderr.splitlines() if line.strip() and not line.startswith((" ", "["))]
        raise SweepError(f"--address {address}: cannot connect to the Ray cluster "
                         f"({(lines[-1] if lines else f'exit {trial.returncode}')[:300]})")
    ray.init(address=address, **quiet)


def run_sweep(name: str, options: SweepOptions) -> SweepOutcome:
    sweep = load_sweep(name)
    sweep_dir = storage_root(options.storage) / sweep.name
    with locked(sweep_dir, "sweep directory"):  # one driver per sweep directory
        return _run_sweep(name, sweep, sweep_dir, options)


def _run_sweep(name: str, sweep: Any, sweep_dir: Path, options: SweepOptions) -> SweepOutcome:
    state, trials = plan(sweep, sweep_dir, options)
    finished_before = [t for t in trials if is_finished(trial_dir(sweep_dir, t.trial_id), t.run.steps)]
    pending = [t for t in trials if t not in finished_before]
    # Before anything is written: a sweep refused for missing demos, an unreachable cluster or
    # resources the local machine lacks leaves nothing behind (no sweep.json "running", no MLflow run).
    demo_sets = prepare_demos(pending, options) if pending else {}
    started_here = start_ray(options, sweep.resources.cpu, sweep.resources.gpu) if pending else False
    try:
        return _launch(name, sweep, sweep_dir, options, state, trials, finished_before, pending, demo_sets)
    finally:
        if started_here:
            ray.shutdown()


def _launch(name: str, sweep: Any, sweep_dir: Path, options: SweepOptions, state: dict[str, Any],
            trials: list[Trial], finished_before: list[Trial], pending: list[Trial],
            demo_sets: dict[str, Demonstrations]) -> SweepOutcome:
    print(f"sweep {sweep.name}: {len(trials)} trials, budget {state['budget']}", file=sys.stderr)
    if state["reduced"]:
        print(f"  REDUCED BUDGET, not the paper's: {state['budget_summary']}", file=sys.stderr)
        if state["budget_note"]:
            print(f"  ({state['budget_note']})", file=sys.stderr)
    print(f"  results: {sweep_dir}", file=sys.stderr)
    if finished_before:
        print(f"  {len(finished_before)} trials finished earlier and are not rerun", file=sys.stderr)
    slow = emulated_bf16_note(pending)
    if slow:
        print(f"  warning: {slow}", file=sys.stderr)
    state.setdefault("git_commit", git_commit())
    state["packages"] = package_versions()
    _merge_trials(state, trials, {**{t.trial_id: {"status": "pending", "error": None} for t in pending},
                                  **{t.trial_id: {"status": "finished", "error": None} for t in finished_before}})
    state["status"] = "running" if pending else sweep_status(state, failed=False)
    _write_state(sweep_dir, state)
    if not pending:
        print(f"sweep {sweep.name}: all {len(trials)} trials are finished", file=sys.stderr)
        return SweepOutcome(sweep_dir, [t.trial_id for t in trials], {}, [])

    tracking = None
    if options.tracking:
        tags = {"sweep": sweep.name, "budget": state["budget"], "reduced": str(state["reduced"]),
                "git_commit": state.get("git_commit") or ""}
        try:
            tracking = start_sweep_run(sweep_dir, sweep.name, tags, state.get("mlflow"))
        except Exception as e:  # noqa: BLE001 - a damaged store: the trials train untracked
            warn(f"MLflow tracking is off for this launch ({first_line(e)}); the trials' run directories keep "
                 "every row")
        else:
            state["mlflow"] = tracking
            _write_state(sweep_dir, state)
            print(f"  MLflow: {ui_command(tracking['uri'])}", file=sys.stderr)

    state["hardware"] = hardware()
    launch = {"started": _now(), "trials": len(pending)}
    t0 = time.time()
    grid: Any = []
    with stop_on_signals(sweep_dir) as stop:  # SIGINT / SIGTERM: trials save at their next step
        try:
            grid = _fit(sweep, sweep_dir, state, pending, len(finished_before), tracking, options, demo_sets)
        except KeyboardInterrupt:  # a second signal: the trials keep their last checkpoints
            stop.signum = stop.signum or signal.SIGINT
    launch.update(ended=_now(), wall_time=round(time.time() - t0, 1))
    if stop.signum is not None:
        launch["interrupted"] = signal.Signals(stop.signum).name

    # What happened, read back from the run directories (the source of truth).
    errors = {}
    for result in grid:
        if result.error is not None:
            message = str(result.error).strip().splitlines()
            errors[result.config["trial"]["trial_id"]] = message[-1] if message else repr(result.error)
    statuses: dict[str, dict[str, Any]] = {}
    finished, failed, unfinished = [t.trial_id for t in finished_before], {}, []
    for t in pending:
        run_dir = trial_dir(sweep_dir, t.trial_id)
        if is_finished(run_dir, t.run.steps):
            finished.append(t.trial_id)
            statuses[t.trial_id] = {"status": "finished", "error": None}
        elif t.trial_id in errors:
            failed[t.trial_id] = errors[t.trial_id]
            statuses[t.trial_id] = {"status": "failed", "error": errors[t.trial_id]}
        else:
            unfinished.append(t.trial_id)
            statuses[t.trial_id] = {"status": "unfinished", "step": read_status(run_dir)["step"]}
    _merge_trials(state, trials, statuses)
    launch.update(finished=len(finished) - len(finished_before), failed=len(failed), unfinished=len(unfinished))
    state.setdefault("launches", []).append(launch)
    state["wall_time"] = round(sum(x["wall_time"] for x in state["launches"]), 1)
    state["status"] = sweep_status(state, bool(failed))
    _write_state(sweep_dir, state)
    if tracking is not None:
        try:
            end_sweep_run(tracking, {"finished": "FINISHED", "failed": "FAILED"}.get(state["status"], "KILLED"))
        except Exception as e:  # noqa: BLE001 - the sweep's results are in place; only its view is behind
            warn(f"the sweep's MLflow run could not be ended ({first_line(e)})")

    if stop.signum is not None:
        saved = {t.trial_id: statuses[t.trial_id]["step"] for t in pending if t.trial_id in unfinished}
        print(f"sweep {sweep.name}: stopped by {signal.Signals(stop.signum).name}; saved "
              + (", ".join(f"{tid} at step {step}" for tid, step in saved.items() if step) or "nothing new")
              + f" ({sweep_dir / 'trials'}, status.json of each)", file=sys.stderr)
    print(f"sweep {sweep.name}: {len(finished)}/{len(trials)} finished, {len(failed)} failed, "
          f"{len(unfinished)} unfinished ({launch['wall_time']:.0f} s)", file=sys.stderr)
    for tid, error in failed.items():
        print(f"  FAILED {tid}: {error}", file=sys.stderr)
    if failed or unfinished:
        print(f"  continue with: harness sweep {name} --resume --storage {options.storage}", file=sys.stderr)
    print(f"  report: harness report {sweep.name} --storage {options.storage}", file=sys.stderr)
    return SweepOutcome(sweep_dir, finished, failed, unfinished, interrupted=stop.signum)


def _fit(sweep: Any, sweep_dir: Path, state: dict[str, Any], pending: list[Trial], done_before: int,
         tracking: dict[str, str] | None, options: SweepOptions, demo_sets: dict[str, Demonstrations]) -> Any:
    cpus = ray.cluster_resources().get("CPU", 0)
    if sweep.resources.cpu > cpus:  # an autoscaling cluster may still grow: say so, let Ray wait
        print(f"  warning: a trial needs {sweep.resources.cpu} CPUs (resources.cpu) but the Ray cluster has "
              f"{cpus:g} now; trials stay pending until a node has that many", file=sys.stderr)
    gpus = ray.cluster_resources().get("GPU", 0)
    if sweep.resources.gpu > gpus:  # (a machine of its own without them was refused: start_ray)
        print(f"  warning: a trial needs {sweep.resources.gpu:g} GPU (resources.gpu) but the Ray cluster has "
              f"{gpus:g} now; trials stay pending until a node with a GPU joins", file=sys.stderr)
    settings = {"sweep": sweep.name, "sweep_dir": str(sweep_dir), "budget": state["budget"],
                "reduced": state["reduced"], "git_commit": state.get("git_commit"), "tracking": tracking}
    title = f"sweep {sweep.name} · budget {state['budget']}{' (REDUCED)' if state['reduced'] else ''}"
    view = ProgressView(
        title,
        {t.trial_id: (t.run.steps, int(read_status(trial_dir(sweep_dir, t.trial_id))["step"])) for t in pending},
        already_done=done_before, refresh=options.refresh, stopping=lambda: stop.requested(sweep_dir) is not None,
    )
    # A failing trial is shown in the progress table and the closing summary (one line each);
    # Tune's own ERROR log line with its traceback would repeat it raw on the console.
    logging.getLogger("ray.tune").setLevel(logging.CRITICAL)
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")  # with verbose=0: Tune prints nothing; ProgressView does
    def resources(config: dict[str, Any]) -> Any:  # each trial's CPUs, GPUs and memory (trial_memory)
        trial = Trial.from_dict(config["trial"])
        return resource_dict_to_pg_factory({"cpu": sweep.resources.cpu, "gpu": sweep.resources.gpu,
                                            "memory": trial_memory(trial)})

    trainable = tune.with_resources(tune.with_parameters(run_trial, demo_sets=demo_sets), resources)
    tuner = tune.Tuner(
        trainable,
        param_space={"trial": tune.grid_search([t.to_dict() for t in pending]), "settings": settings},
        tune_config=tune.TuneConfig(max_concurrent_trials=options.max_concurrent, reuse_actors=True,
                                    trial_name_creator=tune_trial_id, trial_dirname_creator=tune_trial_id),
        run_config=tune.RunConfig(
            name=f"launch-{datetime.now().strftime('%Y%m%d-%H%M%S')}",
            storage_path=str(sweep_dir / RAY_DIR),
            failure_config=tune.FailureConfig(max_failures=options.max_failures),
            checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
            callbacks=[view],
            verbose=0,
        ),
    )
    return tuner.fit()


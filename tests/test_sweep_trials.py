"""A sweep's trial as its Ray worker runs it (``worker.run_trial``), without Ray: the sweep's stop
(``stop.py``) and tracking that fails while the trial trains. Plus the driver's side of a stop:
its signal handler, the progress table, and one real sweep on Ray stopped by SIGINT."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from harness.core.rundir import NOT_DETERMINISTIC, read_status
from harness.sweep import stop
from harness.sweep.grid import expand, load_sweep
from tests.test_sweep import BUDGET, _csv_rows, _mlflow, write_sweep

STEPS = 600


@pytest.fixture
def reports(monkeypatch):
    """Ray Tune's ``report`` replaced by a list (a trial outside Ray); ``reports.hook(row)`` runs
    after each."""
    from ray import tune

    class Reports(list):
        hook = None

    out = Reports()

    def report(metrics, checkpoint=None):
        out.append(dict(metrics))
        if out.hook is not None:
            out.hook(metrics)

    monkeypatch.setattr(tune, "report", report)
    return out


def trial_config(tmp_path: Path, demos_dir: Path, sweep_dir: Path, tracking: bool) -> dict:
    sweep = load_sweep(write_sweep(tmp_path / "tiny.yaml", seeds=[1], variants=None,
                                   budgets={"tiny": {**BUDGET, "steps": STEPS}}))
    (trial,) = expand(sweep, "tiny", demos_dir=str(demos_dir))
    info = None
    if tracking:
        from harness.sweep.tracking import start_sweep_run

        info = start_sweep_run(sweep_dir, "tiny", {"sweep": "tiny"}, None)
    return {"trial": trial.to_dict(), "settings": {"sweep": "tiny", "sweep_dir": str(sweep_dir), "budget": "tiny",
                                                   "reduced": True, "git_commit": None, "tracking": info}}


def run_trial(config: dict) -> None:
    from harness.sweep.worker import run_trial as worker_run_trial

    worker_run_trial(config)


def trial_dir(config: dict) -> Path:
    return Path(config["settings"]["sweep_dir"]) / "trials" / config["trial"]["trial_id"]


def trial_run(client, config: dict):
    runs = client.search_runs([config["settings"]["tracking"]["experiment_id"]],
                              filter_string=f"tags.trial_id = '{config['trial']['trial_id']}'")
    return runs


def same_rows(a: Path, b: Path) -> None:
    assert [{k: v for k, v in r.items() if k not in NOT_DETERMINISTIC} for r in _csv_rows(a)] == [
        {k: v for k, v in r.items() if k not in NOT_DETERMINISTIC} for r in _csv_rows(b)]
    actor_a = torch.load(a / "actor.pt", weights_only=True)
    actor_b = torch.load(b / "actor.pt", weights_only=True)
    assert all(torch.equal(actor_a[k], actor_b[k]) for k in actor_a)


# ---------------------------------------------------------------------- the sweep's stop, in a trial
def test_a_stopped_trial_saves_its_step_and_resumes_as_the_uninterrupted_trial(tmp_path, demos_dir, reports,
                                                                                capsys):
    config = trial_config(tmp_path, demos_dir, tmp_path / "stopped", tracking=True)
    sweep_dir = Path(config["settings"]["sweep_dir"])

    def stop_after_first_evaluation(metrics):
        if "eval/return_mean" in metrics and not stop.stop_path(sweep_dir).exists():
            stop.stop_path(sweep_dir).write_text(str(int(signal.SIGTERM)))
            time.sleep(2 * stop.POLL_SECONDS)  # the watch sees it before the next step

    reports.hook = stop_after_first_evaluation
    run_trial(config)  # returns: a stopped trial is not a failure for Tune to retry
    run_dir = trial_dir(config)
    checkpoint = torch.load(run_dir / "checkpoint.pt", weights_only=True)["loop"]
    status = read_status(run_dir)
    assert status["status"] == "running" and status["step"] == checkpoint["step"] < STEPS
    assert checkpoint["step"] >= int(_csv_rows(run_dir)[0]["step"])
    client = _mlflow(sweep_dir)
    [run] = trial_run(client, config)
    assert run.info.status == "KILLED" and "stopped by SIGTERM" in run.data.tags["interrupted"]

    stop.clear(sweep_dir)
    reports.hook = None
    run_trial(config)
    assert read_status(run_dir) == {"status": "finished", "step": STEPS}
    [run] = trial_run(client, config)
    assert run.info.status == "FINISHED"
    steps = [m.step for m in client.get_metric_history(run.info.run_id, "eval/return_mean")]
    assert steps == [int(r["step"]) for r in _csv_rows(run_dir)]

    whole = trial_config(tmp_path, demos_dir, tmp_path / "whole", tracking=False)
    run_trial(whole)
    same_rows(run_dir, trial_dir(whole))


def test_a_trial_of_a_stopping_sweep_does_not_start(tmp_path, demos_dir, reports):
    config = trial_config(tmp_path, demos_dir, tmp_path / "s", tracking=False)
    Path(config["settings"]["sweep_dir"]).mkdir(parents=True)
    stop.stop_path(config["settings"]["sweep_dir"]).write_text("2")
    run_trial(config)
    assert not trial_dir(config).exists() and reports == []


# ---------------------------------------------------------------------- tracking fails: the trial trains on
RESUME_TRIAL = """
import json, sys
from pathlib import Path
from ray import tune
from harness.sweep.tracking import start_sweep_run
from harness.sweep.worker import run_trial
tune.report = lambda metrics, checkpoint=None: None
path = Path(sys.argv[1])
config = json.loads(path.read_text())
settings = config["settings"]
settings["tracking"] = start_sweep_run(Path(settings["sweep_dir"]), "tiny", {"sweep": "tiny"}, settings["tracking"])
path.write_text(json.dumps(config))
run_trial(config)
from mlflow.tracking import MlflowClient
client = MlflowClient(settings["tracking"]["uri"])
runs = client.search_runs([settings["tracking"]["experiment_id"]],
                          filter_string=f"tags.trial_id = '{config['trial']['trial_id']}'")
print(json.dumps([{"status": r.info.status, "steps": [m.step for m in
                   client.get_metric_history(r.info.run_id, "eval/return_mean")]} for r in runs]))
"""


@pytest.mark.parametrize("damage", ["corrupt mlflow_run.json", "deleted mlflow.db", "a run id not in the store"])
def test_a_tracking_problem_of_an_unfinished_trial_is_a_warning_and_training_goes_on(tmp_path, demos_dir,
                                                                                     reports, capsys, damage):
    config = trial_config(tmp_path, demos_dir, tmp_path / "s", tracking=True)
    sweep_dir = Path(config["settings"]["sweep_dir"])
    run_dir = trial_dir(config)

    class Crash(Exception):
        pass

    def crash_at_second_evaluation(metrics):
        if "eval/return_mean" in metrics and len(_csv_rows(run_dir)) == 2:
            raise Crash

    reports.hook = crash_at_second_evaluation
    with pytest.raises(Crash):
        run_trial(config)
    reports.hook = None
    capsys.readouterr()
    if damage == "corrupt mlflow_run.json":
        (run_dir / "mlflow_run.json").write_text('{"run_id": "abc", "uri"')
    elif damage == "deleted mlflow.db":
        (sweep_dir / "mlflow.db").unlink()
    else:
        stored = json.loads((run_dir / "mlflow_run.json").read_text())
        (run_dir / "mlflow_run.json").write_text(json.dumps({**stored, "run_id": "0" * 32}))
    # The next launch, in new processes as it would be (none holds the old store open): the
    # driver reopens (or, the store gone, recreates) its MLflow run, then the trial resumes.
    (tmp_path / "config.json").write_text(json.dumps(config))
    resumed = subprocess.run([sys.executable, "-c", RESUME_TRIAL, str(tmp_path / "config.json")],
                             capture_output=True, text=True, timeout=600)
    err = resumed.stderr
    assert resumed.returncode == 0, err
    assert read_status(run_dir) == {"status": "finished", "step": STEPS}
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "the trial" in warnings[0], err
    assert "Traceback" not in err
    runs = json.loads(resumed.stdout.strip().splitlines()[-1])
    # one finished MLflow run holds every row of metrics.csv, once: a new run got the earlier rows
    assert [r["status"] for r in runs] == ["FINISHED"]
    assert runs[0]["steps"] == [int(r["step"]) for r in _csv_rows(run_dir)] and len(runs[0]["steps"]) == 3


def test_a_store_that_fails_while_the_trial_trains_stops_only_the_tracking(tmp_path, demos_dir, reports, capsys,
                                                                           monkeypatch):
    from harness.sweep import tracking

    config = trial_config(tmp_path, demos_dir, tmp_path / "s", tracking=True)
    real_log = tracking.TrialTracker._log
    calls = []

    def failing_log(self, row):
        calls.append(row["step"])
        if len(calls) == 2:
            raise RuntimeError("database is malformed")
        return real_log(self, row)

    monkeypatch.setattr(tracking.TrialTracker, "_log", failing_log)
    run_trial(config)
    err = capsys.readouterr().err
    assert read_status(trial_dir(config)) == {"status": "finished", "step": STEPS}
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "database is malformed" in warnings[0] and "trains on" in warnings[0]
    assert len(calls) == 2, "after the failure the tracker logs nothing more"


# ---------------------------------------------------------------------- the driver's side
def test_the_drivers_first_signal_asks_for_a_stop_and_a_second_stops_at_once(tmp_path):
    previous = signal.getsignal(signal.SIGTERM)
    with stop.stop_on_signals(tmp_path) as asked:
        assert os.environ["TUNE_DISABLE_SIGINT_HANDLER"] == "1"
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.2)
        assert asked.signum == signal.SIGTERM and stop.requested(tmp_path) == signal.SIGTERM
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)
    assert signal.getsignal(signal.SIGTERM) == previous and "TUNE_DISABLE_SIGINT_HANDLER" not in os.environ
    assert stop.requested(tmp_path) is None, "the request ends with the launch"


def test_the_progress_table_shows_a_stopped_trial_at_its_step():
    from harness.sweep.progress import ProgressView

    class FakeTrial:
        config = {"trial": {"trial_id": "a"}}

    stopping = []
    view = ProgressView("t", {"a": (1000, 0)}, stopping=lambda: bool(stopping))
    view.on_trial_result(0, [], FakeTrial(), {"step": 420})
    stopping.append(True)
    view.on_trial_complete(0, [], FakeTrial())
    lines = view.lines()
    assert "0/1 done" in lines[0] and "1 stopped" in lines[0]
    assert "stopped" in lines[1] and "420/1000" in lines[1]


@pytest.mark.slow
def test_sigint_to_a_sweep_saves_its_running_trial_and_exits_130(tmp_path, demos_dir):
    """A real sweep on a private Ray: SIGINT once its trial has an evaluation; the trial saves at
    its step, the driver exits 130 with the resume command, sweep.json says unfinished, MLflow's
    parent run is KILLED."""
    sweep_file = write_sweep(tmp_path / "stopme.yaml", name="stopme", seeds=[1], variants=None,
                             budgets={"tiny": {**BUDGET, "steps": 3000, "eval_every": 300}})
    storage = tmp_path / "results"
    sweep_dir = storage / "stopme"
    (trial_id,) = [t.trial_id for t in expand(load_sweep(sweep_file), "tiny")]
    driver = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "sweep", str(sweep_file), "--storage", str(storage),
         "--demos-dir", str(demos_dir), "--refresh", "60"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        env={k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"},
    )
    metrics = sweep_dir / "trials" / trial_id / "metrics.csv"
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not (metrics.exists() and len(metrics.read_text().splitlines()) >= 2):
            assert driver.poll() is None, driver.communicate()
            time.sleep(0.2)
        assert metrics.exists(), "the trial made no evaluation in time"
        driver.send_signal(signal.SIGINT)
        _, err = driver.communicate(timeout=120)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
            driver.wait()
    assert driver.returncode == 130, err
    status = read_status(sweep_dir / "trials" / trial_id)
    assert status["status"] == "running" and 300 <= status["step"] < 3000, status
    assert f"stopped by SIGINT; saved {trial_id} at step {status['step']}" in err
    assert f"continue with: harness sweep {sweep_file} --resume --storage {storage}" in err
    state = json.loads((sweep_dir / "sweep.json").read_text())
    assert state["status"] == "unfinished" and state["launches"][-1]["interrupted"] == "SIGINT"
    assert [t["step"] for t in state["trials"]] == [status["step"]]
    client = _mlflow(sweep_dir)
    parent = client.get_run(state["mlflow"]["parent_run_id"])
    assert parent.info.status == "KILLED"
    assert not stop.stop_path(sweep_dir).exists()
    # (a stopped trial's resume is the uninterrupted trial: test_a_stopped_trial_saves_its_step_...)

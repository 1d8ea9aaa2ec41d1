"""`harness run --track`: a single run in MLflow, laid out as a sweep's trial is."""

from __future__ import annotations

import csv
from pathlib import Path

from harness.sweep.tracking import flatten
from harness.trial.config import read_yaml
from tests.test_cli import TINY, run_cli


def tracked_run(capsys, out: Path, demos_dir: Path, *extra: str) -> None:
    code, _, err = run_cli(capsys, "run", "--demos-dir", str(demos_dir), "--eval-every", "100",
                           "--eval-episodes", "1", "--checkpoint-every", "100", "--threads", "1",
                           "--out", str(out), "--no-progress", "--track", *TINY, *extra)
    assert code == 0, err
    assert f"mlflow ui --backend-store-uri sqlite:///{out.parent.resolve() / 'mlflow.db'}" in err


def client_of(store: Path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(f"sqlite:///{store / 'mlflow.db'}")


def rows_of(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_a_tracked_run_has_a_trials_params_metrics_tags_and_artifacts(capsys, tmp_path, demos_dir, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    out = tmp_path / "runs" / "hopper"
    tracked_run(capsys, out, demos_dir, "--steps", "300", "--seed", "7")
    client = client_of(out.parent)
    experiment = client.get_experiment_by_name("runs")
    [run] = client.search_runs([experiment.experiment_id])
    assert run.info.status == "FINISHED" and run.info.run_name == "hopper"
    assert "mlflow.parentRunId" not in run.data.tags
    assert {k: run.data.tags[k] for k in ("trial_id", "algo", "task", "demos", "seed")} == {
        "trial_id": "hopper", "algo": "asilfd", "task": "Hopper-v5", "demos": "expert", "seed": "7"}
    assert run.data.params == flatten(read_yaml(out / "config.yaml"))
    rows = rows_of(out)
    history = client.get_metric_history(run.info.run_id, "eval/return_mean")
    assert [(m.step, m.value) for m in history] == [(int(r["step"]), float(r["eval/return_mean"])) for r in rows]
    assert {a.path for a in client.list_artifacts(run.info.run_id)} == {"config.yaml", "actor.pt"}
    assert (out.parent / "mlartifacts").is_dir()


def test_resume_with_track_continues_the_same_run_without_logging_a_row_twice(capsys, tmp_path, demos_dir,
                                                                              monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    out = tmp_path / "runs" / "r"
    tracked_run(capsys, out, demos_dir, "--steps", "250")
    code, _, err = run_cli(capsys, "run", "--resume", str(out), "--steps", "500", "--no-progress", "--track")
    assert code == 0, err
    client = client_of(out.parent)
    [run] = client.search_runs([client.get_experiment_by_name("runs").experiment_id])
    steps = [m.step for m in client.get_metric_history(run.info.run_id, "eval/return_mean")]
    assert len(steps) == len(set(steps)) >= 4 and steps[-1] == 500
    # The first budget's closing evaluation (step 250, after the last checkpoint) is not in the
    # uninterrupted run, so metrics.csv drops it on resume; MLflow, which cannot delete a
    # metric step, keeps it. Every other step is the CSV's.
    assert steps == sorted({int(r["step"]) for r in rows_of(out)} | {250})


def test_a_damaged_tracking_store_never_stops_the_run(capsys, tmp_path, demos_dir, monkeypatch):
    """A corrupt mlflow_run.json: one warning, the run found again by its tags; a deleted
    mlflow.db (the next `harness run`, a new process): one warning, a new MLflow run that gets
    every row of metrics.csv. Training results are the data; tracking is a view of them."""
    import json
    import os
    import subprocess
    import sys

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    out = tmp_path / "runs" / "r"
    tracked_run(capsys, out, demos_dir, "--steps", "250")
    (out / "mlflow_run.json").write_text('{"run_id": ')
    code, _, err = run_cli(capsys, "run", "--resume", str(out), "--steps", "400", "--no-progress", "--track")
    assert code == 0, err
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "mlflow_run.json cannot be read" in warnings[0], err
    client = client_of(out.parent)
    [run] = client.search_runs([client.get_experiment_by_name("runs").experiment_id])
    assert run.info.status == "FINISHED"

    (out.parent / "mlflow.db").unlink()
    script = ("import json, os, sys; from harness.cli import main; code = main(sys.argv[1:]); "
              "from mlflow.tracking import MlflowClient; c = MlflowClient(os.environ['STORE']); "
              "runs = c.search_runs([c.get_experiment_by_name('runs').experiment_id]); "
              "print(json.dumps([code, [[r.info.status, [m.step for m in c.get_metric_history(r.info.run_id, "
              "'eval/return_mean')]] for r in runs]]))")
    resumed = subprocess.run([sys.executable, "-c", script, "run", "--resume", str(out), "--steps", "600",
                              "--no-progress", "--track"], capture_output=True, text=True, timeout=600,
                             env={**os.environ, "STORE": f"sqlite:///{out.parent.resolve() / 'mlflow.db'}"})
    assert resumed.returncode == 0, resumed.stderr
    code, runs = json.loads(resumed.stdout.strip().splitlines()[-1])
    warnings = [line for line in resumed.stderr.splitlines() if line.startswith("warning:")]
    assert code == 0 and len(warnings) == 1 and "is not in" in warnings[0], resumed.stderr
    assert [status for status, _ in runs] == ["FINISHED"]
    assert runs[0][1] == [int(r["step"]) for r in rows_of(out)]

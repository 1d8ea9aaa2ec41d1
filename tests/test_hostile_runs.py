"""Hostile cases of runs, sweeps and studies (issue 24, items 2 and 3): work lost or state left
wrong, and hangs. Each refusal is one line on stderr, exit 2, with every directory involved as
it was; a stop saves what it can and says how to continue."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml

from harness.cli import main
from harness.core.rundir import NOT_DETERMINISTIC, read_status
from tests.test_hostile import TINY, refused


def rows(run_dir: Path) -> list[dict[str, str]]:
    path = run_dir / "metrics.csv"
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in NOT_DETERMINISTIC} for row in csv.DictReader(f)]


# ---------------------------------------------------------------------- harness run: SIGINT, SIGTERM
@pytest.mark.slow
def test_a_signalled_run_saves_its_step_says_how_to_resume_and_resumes_bit_identical(tmp_path, capsys, demos_dir):
    """SIGTERM and SIGINT to `harness run` between checkpoints (only checkpoint 0 exists): each
    saves a checkpoint and status.json at the step it came, prints that and the resume command,
    exits 143 / 130; the resumed runs equal an uninterrupted one, metric for metric, weight for
    weight."""
    args = ["--demos-dir", str(demos_dir), "--steps", "800", "--eval-every", "400", "--eval-episodes", "1",
            "--checkpoint-every", "100000", "--threads", "1", "--no-progress", *TINY]
    assert main(["run", *args, "--out", str(tmp_path / "whole")]) == 0
    capsys.readouterr()
    for signum, code in ((signal.SIGTERM, 143), (signal.SIGINT, 130)):
        out = tmp_path / signal.Signals(signum).name
        proc = subprocess.Popen([sys.executable, "-m", "harness.cli", "run", *args, "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            deadline = time.time() + 180
            while time.time() < deadline and not rows(out):
                assert proc.poll() is None, proc.communicate()
                time.sleep(0.05)
            assert rows(out), "the run made no evaluation in time"
            proc.send_signal(signum)
            stdout, stderr = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == code, (proc.returncode, stderr)
        status = read_status(out)
        step = torch.load(out / "checkpoint.pt", weights_only=True)["loop"]["step"]
        assert status == {"status": "running", "step": step} and 400 <= step < 800, status
        assert f"stopped by {signal.Signals(signum).name} at step {step}: saved {out / 'checkpoint.pt'}" in stderr
        assert f"continue with: harness run --resume {out}\n" in stderr
        assert "Traceback" not in stderr
        assert main(["run", "--resume", str(out), "--no-progress"]) == 0
        capsys.readouterr()
        assert rows(out) == rows(tmp_path / "whole")
        a = torch.load(out / "actor.pt", weights_only=True)
        b = torch.load(tmp_path / "whole" / "actor.pt", weights_only=True)
        assert all(torch.equal(a[k], b[k]) for k in a)


# ---------------------------------------------------------------------- harness tune: the study
def tune_args(storage: Path, demos_dir: Path, *extra: str) -> list[str]:
    return ["tune", "lambda", "--task", "Hopper-v5", "--storage", str(storage), "--demos-dir", str(demos_dir),
            "--budget", "paper", "--steps", "400", "--eval-every", "200", "--eval-episodes", "1", "--threads", "1",
            *extra]


def test_a_second_tuner_of_a_running_study_is_refused_before_it_touches_it(capsys, tmp_path, demos_dir):
    import optuna

    from harness.tune.study import TuneOptions, Tuning

    storage = tmp_path / "results"
    first = Tuning(TuneOptions(task="Hopper-v5", storage=str(storage), budget="paper", steps=400, eval_every=200,
                               eval_episodes=1, threads=1, demos_dir=str(demos_dir)))
    study = first.study(resume=False)
    running = study.ask()  # the first tuner's trial in progress
    first.space.suggest(running, first.run.steps)
    try:
        refused(capsys, tune_args(storage, demos_dir, "--resume"), [storage],
                f"study directory {first.dir} is in use by process {os.getpid()}")
        states = [t.state.name for t in optuna.load_study(study_name="lambda", storage=first.storage_url).trials]
        assert states == ["RUNNING"], "the first tuner's trial was left alone"
    finally:
        first.close()
    assert not (first.dir / "trials").exists()


def test_a_restarted_study_draws_new_parameters_instead_of_replaying_trial_0(tmp_path):
    import optuna

    from harness.tune.study import TuneOptions, Tuning

    options = TuneOptions(task="Hopper-v5", storage=str(tmp_path), budget="paper", steps=400)
    tuning = Tuning(options)
    study = tuning.study(resume=False)
    first = study.ask()
    params_0 = tuning.space.suggest(first, tuning.run.steps)
    study.tell(first, 0.5)
    killed = study.ask()  # running when the tuner was killed (kill -9): continued, not re-drawn
    params_1 = tuning.space.suggest(killed, tuning.run.steps)
    tuning.close()
    # the premise: the study's seeded sampler, started again, draws trial 0's parameters first
    replay = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=options.seed))
    assert Tuning(options).space.suggest(replay.ask(), tuning.run.steps) == params_0

    again = Tuning(options)
    study = again.study(resume=True)
    (continued,) = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    assert again.space.suggest(optuna.Trial(study, again.trial_id(continued.number)), again.run.steps) == params_1
    params_2 = again.space.suggest(study.ask(), again.run.steps)
    assert params_2 != params_0 and params_2 != params_1
    again.close()
    # and a second restart draws others again
    third = Tuning(options)
    params_3 = third.space.suggest(third.study(resume=True).ask(), third.run.steps)
    assert params_3 not in (params_0, params_1, params_2)
    third.close()


@pytest.mark.parametrize("content", ["empty", "foreign", "other study"])
def test_tune_resume_refuses_a_file_that_is_not_its_study(capsys, tmp_path, demos_dir, content):
    import sqlite3

    import optuna

    study_dir = tmp_path / "results" / "tune_lambda_Hopper-v5"
    study_dir.mkdir(parents=True)
    db = study_dir / "optuna.db"
    if content == "empty":
        db.touch()
        needle = "it is empty"
    elif content == "foreign":
        with sqlite3.connect(db) as conn:
            conn.execute("CREATE TABLE notes (text TEXT)")
        needle = "an SQLite database of something else (tables: notes)"
    else:
        optuna.create_study(study_name="ratio", storage=f"sqlite:///{db}")
        needle = "it holds no study named 'lambda' (ratio)"
    refused(capsys, tune_args(tmp_path / "results", demos_dir, "--resume"), [tmp_path],
            f"{db} is not a lambda study of `harness tune`", needle)


@pytest.mark.parametrize("option", ["--eval-every", "--eval-episodes", "--threads", "--steps"])
def test_tune_refuses_zero_as_run_does_instead_of_taking_the_default(capsys, tmp_path, demos_dir, option):
    args = tune_args(tmp_path / "results", demos_dir)
    args[args.index(option) + 1] = "0"
    refused(capsys, args, [tmp_path], f"{option} must be at least 1, got 0")


# ---------------------------------------------------------------------- harness sweep: resume, hangs
def sweep_file(tmp_path: Path, name: str = "s", **changes) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, "algorithms": ["td3"], "tasks": ["Hopper-v5"], "demos": ["none"],
                                    "seeds": [1], "budget": "smoke", **changes}))
    return path


@pytest.mark.parametrize("owner, needle", [
    ({"name": "s", "source": "/elsewhere/s.yaml"}, "belongs to sweep 's' of /elsewhere/s.yaml, not to 's' of"),
    ({"name": "other"}, "belongs to sweep 'other' of None, not to 's' of"),
])
def test_sweep_resume_refuses_the_sweep_json_of_another_sweep(capsys, tmp_path, owner, needle):
    sweep = sweep_file(tmp_path)
    state = tmp_path / "results" / "s" / "sweep.json"
    state.parent.mkdir(parents=True)
    state.write_text(json.dumps({**owner, "budget": "smoke", "trials": []}))
    refused(capsys, ["sweep", str(sweep), "--storage", str(tmp_path / "results"), "--resume", "--no-tracking"],
            [tmp_path], str(state), needle, "another --storage")


def test_a_sweep_json_names_its_file_by_any_path_to_it(tmp_path, monkeypatch):
    from harness.sweep.driver import check_owner
    from harness.sweep.grid import load_sweep

    monkeypatch.chdir(tmp_path)
    sweep = load_sweep(str(sweep_file(tmp_path)))
    check_owner({"name": "s", "source": "s.yaml"}, sweep, tmp_path / "sweep.json")  # relative, same file
    check_owner({"budget": "smoke", "trials": []}, sweep, tmp_path / "sweep.json")  # written before the keys
    shipped = load_sweep("ablation_ratio")  # a shipped sweep, seen from another checkout
    check_owner({"name": "ablation_ratio", "source": "/old/checkout/sweeps/ablation_ratio.yaml"}, shipped,
                tmp_path / "sweep.json")


def test_an_address_where_no_cluster_answers_fails_at_once_writing_nothing(capsys, tmp_path):
    start = time.perf_counter()
    refused(capsys, ["sweep", str(sweep_file(tmp_path)), "--storage", str(tmp_path / "results"),
                     "--address", "127.0.0.1:1"], [tmp_path],
            "--address 127.0.0.1:1: no Ray cluster answers there", "ray start --head")
    assert time.perf_counter() - start < 30
    assert not (tmp_path / "results").exists(), "no sweep.json, no MLflow store"


def test_an_address_that_never_answers_fails_within_the_deadline(capsys, tmp_path, monkeypatch):
    import socket

    from harness.sweep import driver

    monkeypatch.setattr(driver, "CONNECT_SECONDS", 3)
    monkeypatch.setattr(driver.subprocess, "run", _hang)
    with socket.socket() as silent:  # takes connections, never speaks
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        address = f"127.0.0.1:{silent.getsockname()[1]}"
        refused(capsys, ["sweep", str(sweep_file(tmp_path)), "--storage", str(tmp_path / "results"),
                         "--address", address], [tmp_path], f"--address {address}: no Ray cluster answered there "
                                                            "within 3 s")
    assert not (tmp_path / "results").exists()


def _hang(*args, timeout, **kwargs):
    """``subprocess.run`` of a Ray connection that hangs (as Ray does against a silent port)."""
    time.sleep(0.1)
    raise subprocess.TimeoutExpired(args[0], timeout)


def test_a_gpu_trial_on_a_machine_without_gpus_is_refused_up_front(capsys, tmp_path, monkeypatch):
    import ray

    calls = []
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", lambda **kwargs: calls.append("init"))
    monkeypatch.setattr(ray, "cluster_resources", lambda: {"CPU": 2.0})  # what Ray sees here: no GPU
    monkeypatch.setattr(ray, "shutdown", lambda: calls.append("shutdown"))
    refused(capsys, ["sweep", str(sweep_file(tmp_path, resources={"cpu": 1, "gpu": 0.5})),
                     "--storage", str(tmp_path / "results")], [tmp_path],
            "a trial needs 0.5 GPU (resources.gpu) but the local machine has none")
    assert calls == ["init", "shutdown"] and not (tmp_path / "results").exists()


def test_estimate_of_a_huge_grid_fails_fast_with_its_size(capsys, tmp_path):
    sweep = sweep_file(tmp_path, seeds=list(range(1000)), max_trials=10**6,
                       variants={"gamma": [round(0.5 + i * 0.0004, 6) for i in range(1000)]})  # 10⁶ trials
    start = time.perf_counter()
    refused(capsys, ["sweep", str(sweep), "--estimate"], [tmp_path],
            "the grid has 1000 configurations (algorithm × task × variant) to probe, more than 50", "--only")
    assert time.perf_counter() - start < 30


def test_resuming_a_run_whose_config_was_edited_to_another_task_names_the_task_it_trained_on(
        capsys, tmp_path, demos_dir):
    run_dir = tmp_path / "r"
    assert main(["run", "--algo", "asilfd", "--task", "Hopper-v5", "--demos", "expert", "--demos-dir", str(demos_dir),
                 "--steps", "120", "--eval-every", "100", "--eval-episodes", "1", "--checkpoint-every", "60",
                 "--threads", "1", "--precision", "fp32", "--out", str(run_dir), *TINY]) == 0
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    config["run"]["task"] = "Ant-v5"
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    capsys.readouterr()
    refused(capsys, ["run", "--resume", str(run_dir), "--steps", "240"], [run_dir],
            "holds a policy for Hopper-v5, but config.yaml says task Ant-v5", "put back task: Hopper-v5")

"""λ tuning with Optuna: the `lambda: tuned` hook, and a 3-trial study killed mid-trial and resumed."""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time

import pytest
import yaml

from harness.core.errors import ConfigError, HarnessError
from harness.tune.tuned import resolve_tuned, suggest_lambda

TINY = ["--set", "hidden=[16,16]", "--set", "num_critics=2", "--set", "batch_size=32", "--set", "start_steps=100"]


def test_lambda_tuned_resolves_and_rescales(tmp_path, monkeypatch):
    monkeypatch.setenv("HARNESS_TUNED_DIR", str(tmp_path))
    (tmp_path / "lambda_Hopper-v5.yaml").write_text(yaml.safe_dump({
        "task": "Hopper-v5", "steps": 50_000,
        "params": {"lambda_schedule": "cosine", "lambda0": 0.8, "lambda_min": 0.1, "lambda_horizon": 20_000},
    }))
    resolved = resolve_tuned({"lambda": "tuned", "ratio": 0.5, "lambda_min": 0.0}, "Hopper-v5", 500_000)
    # horizons scale with the budget; parameters given beside `lambda` win
    assert resolved == {"lambda_schedule": "cosine", "lambda0": 0.8, "lambda_min": 0.0,
                        "lambda_horizon": 200_000, "ratio": 0.5}
    assert resolve_tuned({"ratio": 0.5}, "Hopper-v5", 1000) == {"ratio": 0.5}
    with pytest.raises(ConfigError, match="lambda_Walker2d-v5.yaml does not exist; run `harness tune lambda"):
        resolve_tuned({"lambda": "tuned"}, "Walker2d-v5", 1000)
    with pytest.raises(ConfigError, match="was tuned for Hopper-v5, not Ant-v5"):
        resolve_tuned({"lambda": str(tmp_path / "lambda_Hopper-v5.yaml")}, "Ant-v5", 1000)
    with pytest.raises(ConfigError, match="neither 'tuned' nor"):
        resolve_tuned({"lambda": 0.5}, "Hopper-v5", 1000)


def test_search_space_is_valid_for_asilfd():
    import optuna

    from harness.core.tasks import get_task
    from harness.trial.registry import get_algo

    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    seen = set()
    for _ in range(30):
        params = suggest_lambda(study.ask(), 50_000)
        get_algo("asilfd").make_config(get_task("Hopper-v5"), params)  # every point builds
        assert params["lambda_min"] <= params["lambda0"]
        seen.add(params["lambda_schedule"])
    assert seen == {"step", "linear", "exponential", "cosine", "constant"}


@pytest.mark.slow
def test_study_killed_mid_trial_resumes_that_trial(tmp_path, demos_dir):
    import optuna

    from harness.cli import main

    storage = tmp_path / "results"
    out = tmp_path / "tuned" / "lambda_Hopper-v5.yaml"
    args = ["tune", "lambda", "--task", "Hopper-v5", "--trials", "3", "--budget", "paper", "--steps", "600",
            "--eval-every", "200", "--eval-episodes", "1", "--threads", "1", "--storage", str(storage),
            "--out", str(out), "--demos-dir", str(demos_dir), *TINY]
    study_dir = storage / "tune_lambda_Hopper-v5"
    proc = subprocess.Popen([sys.executable, "-m", "harness.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)

    def rows(n: int) -> int:
        path = study_dir / "trials" / str(n) / "metrics.csv"
        return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0

    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (out.exists() and rows(1) >= 1):
            assert proc.poll() is None, "the study ended before it could be interrupted"
            time.sleep(0.1)
        assert out.exists() and rows(1) >= 1, "trial 1 did not get going in time"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    first = (study_dir / "trials" / "0" / "metrics.csv").read_bytes()
    interrupted = optuna.load_study(study_name="lambda", storage=f"sqlite:///{study_dir / 'optuna.db'}")
    assert [t.state.name for t in interrupted.trials] == ["COMPLETE", "RUNNING"]
    params_1 = interrupted.trials[1].params

    assert main(args + ["--resume"]) == 0
    study = optuna.load_study(study_name="lambda", storage=f"sqlite:///{study_dir / 'optuna.db'}")
    # Trial 1 was continued (same number, same parameters), not failed and re-sampled.
    assert [t.number for t in study.trials] == [0, 1, 2]
    assert all(t.state.name in ("COMPLETE", "PRUNED") for t in study.trials)
    assert study.trials[1].params == params_1
    assert (study_dir / "trials" / "0" / "metrics.csv").read_bytes() == first  # not rerun
    for trial in study.trials:
        steps = [int(line.split(",")[0]) for line in
                 (study_dir / "trials" / str(trial.number) / "metrics.csv").read_text().splitlines()[1:]]
        assert len(steps) == 3 and steps[-1] == 600 and len(set(steps)) == 3
        assert sorted(trial.intermediate_values) == [0, 1, 2]
    best = yaml.safe_load(out.read_text())
    assert best["task"] == "Hopper-v5" and best["steps"] == 600 and best["finished_trials"] == 3
    assert best["best_value"] == pytest.approx(study.best_value)
    assert best["params"] == study.best_trial.user_attrs["params"]
    # `harness run --set lambda=FILE` takes the tuned schedule, rescaled to its own budget.
    resolved = resolve_tuned({"lambda": str(out)}, "Hopper-v5", 1200)
    assert resolved["lambda_schedule"] == best["params"]["lambda_schedule"]
    for key in ("lambda_horizon", "lambda_interval"):
        if key in best["params"]:
            assert resolved[key] == max(1, round(best["params"][key] * 2))
    assert json.dumps(resolved)


def test_the_printed_instruction_reads_the_file_where_it_was_written(tmp_path, monkeypatch):
    from harness.tune.tuned import how_to_use, tuned_file

    monkeypatch.setenv("HARNESS_TUNED_DIR", str(tmp_path / "default"))
    content = yaml.safe_dump({"task": "Hopper-v5", "steps": 1000, "params": {"lambda0": 0.7}})
    for path in (tuned_file("Hopper-v5"), tmp_path / "elsewhere" / "mine.yaml"):  # default and --out
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(content)
        hint = how_to_use(path, "Hopper-v5")
        spec = hint.split("--set lambda=")[1].split("`")[0]
        assert resolve_tuned({"lambda": spec}, "Hopper-v5", 1000) == {"lambda0": 0.7}, hint
        assert f"lambda: {spec}" in hint
    assert "--set lambda=tuned`" in how_to_use(tuned_file("Hopper-v5"), "Hopper-v5")


def _normalised_auc_of(run_dir, basic_reward: float) -> float:
    lines = (run_dir / "metrics.csv").read_text().splitlines()
    column = lines[0].split(",").index("eval/return_mean")
    returns = [float(line.split(",")[column]) for line in lines[1:]]
    assert returns, run_dir
    return sum(r / basic_reward for r in returns) / len(returns)


def _dry_run_of(capsys, hint: str, demos_dir) -> str:
    """Apply the printed command as printed (through the CLI's own parser) with --dry-run."""
    from harness.cli import main

    command = shlex.split(hint.split("`")[1])
    assert command[:2] == ["harness", "run"], hint
    capsys.readouterr()
    assert main([*command[1:], "--dry-run", "--demos-dir", str(demos_dir)]) == 0
    return capsys.readouterr().out


@pytest.mark.slow
def test_ratio_over_two_seeds_scores_their_mean_and_its_instruction_works(tmp_path, monkeypatch, capsys, demos_dir):
    import optuna

    from harness.cli import main

    monkeypatch.setenv("HARNESS_TUNED_DIR", str(tmp_path / "tuned"))
    storage = tmp_path / "results"
    assert main(["tune", "ratio", "--task", "Hopper-v5", "--seeds", "10,20", "--trials", "2", "--budget", "paper",
                 "--steps", "400", "--eval-every", "200", "--eval-episodes", "1", "--threads", "1",
                 "--storage", str(storage), "--demos-dir", str(demos_dir), *TINY]) == 0
    printed = capsys.readouterr().out
    study_dir = storage / "tune_ratio_Hopper-v5"
    study = optuna.load_study(study_name="ratio", storage=f"sqlite:///{study_dir / 'optuna.db'}")
    assert [t.state.name for t in study.trials] == ["COMPLETE", "COMPLETE"]
    for trial in study.trials:
        assert 0.0 <= trial.params["ratio"] <= 0.75
        runs = {seed: study_dir / "trials" / str(trial.number) / f"Hopper-v5_s{seed}" for seed in (10, 20)}
        for seed, run_dir in runs.items():
            assert yaml.safe_load((run_dir / "config.yaml").read_text())["run"]["seed"] == seed
        # the score is the mean over the trial's runs of their normalised AUC
        assert trial.value == pytest.approx(sum(_normalised_auc_of(d, 3500) for d in runs.values()) / 2)
        assert trial.intermediate_values == {}  # several runs: no pruning, only the final score
    best = yaml.safe_load((tmp_path / "tuned" / "ratio_Hopper-v5.yaml").read_text())
    assert best["space"] == "ratio" and best["seeds"] == [10, 20]
    assert best["params"] == study.best_trial.user_attrs["params"]
    hint = printed.splitlines()[-1]
    assert "--set tuned=ratio`" in hint and "params: {asilfd: {tuned: ratio}}" in hint
    assert f"  ratio: {best['params']['ratio']}\n" in _dry_run_of(capsys, hint, demos_dir)


@pytest.mark.slow
def test_two_tasks_in_parallel_on_ray_and_the_printed_path_serves_both(tmp_path, capsys, demos_dir):
    import optuna

    from harness.cli import main

    storage, out = tmp_path / "results", tmp_path / "mine.yaml"
    assert main(["tune", "lambda+ratio", "--task", "Hopper-v5,Walker2d-v5", "--trials", "2", "--parallel", "2",
                 "--budget", "paper", "--steps", "400", "--eval-every", "200", "--eval-episodes", "1",
                 "--storage", str(storage), "--out", str(out), "--demos-dir", str(demos_dir), *TINY]) == 0
    printed = capsys.readouterr().out
    study_dir = storage / "tune_lambda+ratio_Hopper-v5+Walker2d-v5"
    study = optuna.load_study(study_name="lambda+ratio", storage=f"sqlite:///{study_dir / 'optuna.db'}")
    assert sorted(t.state.name for t in study.trials) == ["COMPLETE", "COMPLETE"]
    # both trials were asked for before either was told: they ran at once
    assert max(t.datetime_start for t in study.trials) < min(t.datetime_complete for t in study.trials)
    for trial in study.trials:
        runs = [(study_dir / "trials" / str(trial.number) / f"{task}_s10", basic)
                for task, basic in (("Hopper-v5", 3500), ("Walker2d-v5", 3400))]
        assert trial.value == pytest.approx(sum(_normalised_auc_of(d, b) for d, b in runs) / 2)
    best = yaml.safe_load(out.read_text())
    assert best["tasks"] == ["Hopper-v5", "Walker2d-v5"] and set(best["params"]) >= {"ratio", "lambda0"}
    hint = printed.splitlines()[-1]
    assert f"--set tuned={out}`" in hint and "--task Walker2d-v5" in hint
    config = _dry_run_of(capsys, hint, demos_dir)
    assert f"  ratio: {best['params']['ratio']}\n" in config and f"  lambda0: {best['params']['lambda0']}\n" in config
    walker = resolve_tuned({"tuned": str(out)}, "Walker2d-v5", 400)
    assert walker["ratio"] == best["params"]["ratio"]
    with pytest.raises(ConfigError, match="was tuned for Hopper-v5\\+Walker2d-v5, not Ant-v5"):
        resolve_tuned({"tuned": str(out)}, "Ant-v5", 400)


def test_tuned_keys_name_their_space_and_refuse_what_is_not_theirs(tmp_path, monkeypatch):
    from harness.tune.tuned import how_to_use, tuned_file

    monkeypatch.setenv("HARNESS_TUNED_DIR", str(tmp_path))
    tuned_file("Hopper-v5", space="ratio").write_text(yaml.safe_dump(
        {"space": "ratio", "tasks": ["Hopper-v5"], "steps": 1000, "params": {"ratio": 0.4}}))
    assert resolve_tuned({"tuned": "ratio", "hidden": [8]}, "Hopper-v5", 1000) == {"ratio": 0.4, "hidden": [8]}
    assert resolve_tuned({"tuned": "ratio", "ratio": 0.1}, "Hopper-v5", 1000) == {"ratio": 0.1}  # beside wins
    assert "--set tuned=ratio`" in how_to_use(tuned_file("Hopper-v5", space="ratio"), "Hopper-v5", "ratio")
    with pytest.raises(ConfigError, match="is neither a tuning space"):
        resolve_tuned({"tuned": "gamma"}, "Hopper-v5", 1000)
    with pytest.raises(ConfigError, match="ratio_Walker2d-v5.yaml does not exist; run `harness tune ratio"):
        resolve_tuned({"tuned": "ratio"}, "Walker2d-v5", 1000)
    # a ratio file is not a λ schedule
    with pytest.raises(ConfigError, match="'ratio' is not a parameter of the lambda space"):
        resolve_tuned({"lambda": str(tuned_file("Hopper-v5", space="ratio"))}, "Hopper-v5", 1000)
    # a file claiming the ratio space may hold nothing else
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"space": "ratio", "task": "Hopper-v5", "steps": 1000,
                                   "params": {"ratio": 0.4, "gamma": 0.9}}))
    with pytest.raises(ConfigError, match="'gamma' is not a parameter of the ratio space"):
        resolve_tuned({"tuned": str(bad)}, "Hopper-v5", 1000)


def test_tune_refuses_fixing_what_it_tunes_and_repeated_seeds(tmp_path, capsys):
    from harness.cli import main

    for args, needle in ((["ratio", "--set", "ratio=0.5"], "--set ratio: the ratio parameters are what is tuned"),
                         (["lambda+ratio", "--set", "lambda0=1"], "--set lambda0: the lambda+ratio parameters"),
                         (["ratio", "--seeds", "10,10"], "--seeds 10,10: a seed is named twice"),
                         (["ratio", "--parallel", "0"], "--parallel must be at least 1")):
        assert main(["tune", *args, "--task", "Hopper-v5", "--storage", str(tmp_path)]) == 2
        assert needle in capsys.readouterr().err


@pytest.mark.slow
def test_parallel_resume_continues_a_running_trial_with_its_parameters(tmp_path, demos_dir):
    from harness.cli import main
    from harness.tune.study import TuneOptions, Tuning

    common = ["--task", "Hopper-v5", "--seeds", "10,20", "--trials", "2", "--parallel", "2", "--budget", "paper",
              "--steps", "400", "--eval-every", "200", "--eval-episodes", "1", "--storage", str(tmp_path / "results"),
              "--out", str(tmp_path / "ratio.yaml"), "--demos-dir", str(demos_dir), *TINY]
    tuning = Tuning(TuneOptions(task="Hopper-v5", space="ratio", seeds=[10, 20], budget="paper", steps=400,
                                eval_every=200, eval_episodes=1, threads=1, parallel=2,
                                storage=str(tmp_path / "results"), demos_dir=str(demos_dir), fixed=TINY[1::2]))
    study = tuning.study(resume=False)
    running = study.ask()  # as a killed process leaves it: asked, sampled, never told
    params = tuning.space.suggest(running, tuning.run.steps)
    tuning.close()  # and, being dead, no longer holding the study's lock
    assert main(["tune", "ratio", *common, "--resume"]) == 0
    trials = study.trials
    assert [t.state.name for t in trials] == ["COMPLETE", "COMPLETE"]
    assert trials[0].params == running.params and trials[0].user_attrs["params"] == params


def test_a_lambda_study_from_before_spaces_resumes(tmp_path):
    import optuna

    from harness.tune.study import TuneOptions, Tuning

    tuning = Tuning(TuneOptions(task="Hopper-v5", storage=str(tmp_path)))
    tuning.dir.mkdir(parents=True)
    old = optuna.create_study(study_name="lambda", storage=tuning.storage_url, direction="maximize")
    legacy = {k: tuning.settings[k] for k in ("demos", "seed", "budget", "steps")}
    old.set_user_attr("settings", {**legacy, "task": "Hopper-v5", "fixed": tuning.fixed["Hopper-v5"]})
    assert tuning.study(resume=True).study_name == "lambda"
    assert tuning.run.precision == "fp32", "a study from before precision auto ran, and goes on, in fp32"
    tuning.close()
    other = Tuning(TuneOptions(task="Hopper-v5", seeds=[10, 20], storage=str(tmp_path)))
    with pytest.raises(HarnessError, match=r"was tuned with other settings \(seeds: \[\[10\]\]\)"):
        other.study(resume=True)

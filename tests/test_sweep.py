"""Sweeps: the sweep-file schema, and real (tiny) sweeps on local Ray with MLflow tracking,
a crashing trial, a trial that keeps failing, and a driver killed mid-way then resumed."""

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
import yaml

from harness.core.rundir import demos_tag, safe_id
from harness.sweep import grid
from harness.sweep.errors import SweepError
from harness.sweep.grid import expand, load_sweep, parse_only, select
from tests.sweep_failures import FAILED_ONCE_MARKER, FAILURES_ENV

REPO = Path(__file__).resolve().parents[1]

TINY = {"hidden": [16, 16], "num_critics": 2, "batch_size": 32, "start_steps": 100}
BUDGET = {"steps": 600, "eval_every": 200, "eval_episodes": 1, "checkpoint_every": 300}


def write_sweep(path: Path, name: str = "tiny", **changes) -> Path:
    spec = {"name": name, "algorithms": ["asilfd"], "tasks": ["Hopper-v5"], "demos": ["expert"],
            "seeds": [1, 2], "params": {"all": TINY}, "variants": {"ratio": [0.25, 0.5]},
            "budget": "tiny", "budgets": {"tiny": BUDGET}}
    spec.update(changes)
    path.write_text(yaml.safe_dump(spec))
    return path


# ---------------------------------------------------------------------- schema (no Ray)
@pytest.mark.parametrize("changes, message", [
    ({"seed": [1]}, "tiny.yaml: seed: unknown key. Did you mean 'seeds'?"),
    ({"compile": "yes"}, "tiny.yaml: compile: must be true or false, got 'yes'"),
    ({"compile": 1}, "tiny.yaml: compile: must be true or false, got 1"),
    ({"compile": True, "algorithms": ["asilfd", "iql"], "variants": []},
     "tiny.yaml: compile: iql cannot be compiled (--compile: the TD3 family)"),
    ({"seeds": "ten"}, "tiny.yaml: seeds: must be a non-empty list of integers, not a string"),
    ({"seeds": [1, "2"]}, "tiny.yaml: seeds: must be an integer, not a string '2'"),
    ({"algorithms": ["asilfdd"]}, "tiny.yaml: algorithms: unknown algorithm 'asilfdd'. Did you mean 'asilfd'?"),
    ({"tasks": ["Hopper-v4"]}, "tiny.yaml: tasks: unknown task 'Hopper-v4'. Did you mean 'Hopper-v5'?"),
    ({"budgets": {"tiny": {**BUDGET, "steps": 0}}}, "tiny.yaml: budgets.tiny.steps: must be at least 1, got 0"),
    ({"budgets": {"tiny": {**BUDGET, "evals": 3}}}, "tiny.yaml: budgets.tiny.evals: unknown key."),
    ({"resources": {"cpus": 2}}, "tiny.yaml: resources.cpus: unknown key. Did you mean 'cpu'?"),
    ({"params": {"redq": {}}}, "tiny.yaml: params.redq: is neither 'all' nor one of the sweep's algorithms"),
    ({"variants": {"ratio": 0.5}}, "tiny.yaml: variants.ratio: must be a non-empty list of values, not float"),
    ({"variants": {"ratoi": [0.5]}}, "unknown key 'ratoi'. Did you mean 'ratio'?"),
    ({"variants": {"ratio": [2.0]}}, "variant ratio=2.0: asilfd params: ratio must be in [0, 1)"),
    ({"params": {"all": {"hidden": "big"}}}, "config key 'hidden': 'big' is not a valid"),
    ({"budget": "huge"}, "tiny.yaml: budget: unknown budget 'huge'."),
])
def test_malformed_sweep_file_names_file_key_and_problem(tmp_path, changes, message):
    path = write_sweep(tmp_path / "tiny.yaml", **changes)
    with pytest.raises(SweepError) as e:
        load_sweep(path)
    assert str(path) in str(e.value)
    assert message in str(e.value)


def test_not_yaml_mapping_and_unknown_sweep_name(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("- just\n- a list\n")
    with pytest.raises(SweepError, match="sweep file .*bad.yaml must hold a mapping"):
        load_sweep(path)
    with pytest.raises(SweepError, match="unknown sweep 'paper_tabel1'. Did you mean 'paper_table1'"):
        load_sweep("paper_tabel1")


def test_grid_budgets_and_only(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path / "tiny.yaml"))
    trials = expand(sweep, "tiny")
    assert [t.trial_id for t in trials] == [
        "asilfd_Hopper-v5_expert_ratio=0.25_s1", "asilfd_Hopper-v5_expert_ratio=0.25_s2",
        "asilfd_Hopper-v5_expert_ratio=0.5_s1", "asilfd_Hopper-v5_expert_ratio=0.5_s2"]
    assert trials[2].overrides == {**TINY, "ratio": 0.5} and trials[2].run.steps == 600
    # smoke scales every *_steps parameter (start_steps 100 → 100·0.025 → 2) and keeps the networks
    smoke = expand(sweep, "smoke")[0]
    assert smoke.overrides["start_steps"] == 2 and smoke.overrides["hidden"] == [16, 16]
    assert smoke.run.steps == 1000 and smoke.run.eval_episodes == 2
    assert sweep.budgets["smoke"].reduced() and not sweep.budgets["paper"].reduced()
    picked = select(trials, parse_only(["variant=ratio=0.5,seed=2|1"]))
    assert [t.trial_id for t in picked] == [t.trial_id for t in trials[2:]]
    with pytest.raises(SweepError, match="no trial has it"):
        select(trials, parse_only(["task=Walker2d-v5"]))
    with pytest.raises(SweepError, match="unknown key 'algorithm'. Did you mean 'algo'"):
        parse_only(["algorithm=asilfd"])


def test_two_demo_files_with_one_name_are_an_error_not_a_lost_trial(tmp_path):
    path = write_sweep(tmp_path / "tiny.yaml", demos=["a/expert.npz", "b/expert.npz"])
    with pytest.raises(SweepError, match="the same trial id .asilfd_Hopper-v5_expert_ratio=0.25_s1."):
        load_sweep(path)


def test_shipped_sweeps_load():
    for name, count in [("ablation_ratio", 48), ("ablation_constraint", 24), ("ablation_lambda", 60)]:
        assert len(expand(load_sweep(name), "smoke")) == count


# ---------------------------------------------------------------------- real sweeps on Ray
@pytest.fixture(scope="module")
def ray_session(tmp_path_factory):
    """One local Ray for the module: it takes seconds to start. Its workers install the failures of
    ``tests/sweep_failures.py``; the fixture yields the file that lists them (absent: none)."""
    import ray

    failures = tmp_path_factory.mktemp("failures") / "failures.json"
    env = {"PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p),
           FAILURES_ENV: str(failures)}
    ray.init(address="local", num_cpus=2, include_dashboard=False, object_store_memory=100 * 1024**2,
             logging_level="WARNING", log_to_driver=False,
             runtime_env={"env_vars": env, "worker_process_setup_hook": "tests.sweep_failures.install"})
    yield failures
    ray.shutdown()


def _mlflow(sweep_dir: Path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(f"sqlite:///{sweep_dir / 'mlflow.db'}")


def _children(client, sweep_dir: Path) -> dict:
    info = json.loads((sweep_dir / "sweep.json").read_text())["mlflow"]
    runs = client.search_runs([info["experiment_id"]])
    parents = [r for r in runs if "mlflow.parentRunId" not in r.data.tags]
    assert [p.info.run_id for p in parents] == [info["parent_run_id"]]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == info["parent_run_id"]]
    assert len(children) == len(runs) - 1
    by_trial = {r.data.tags["trial_id"]: r for r in children}
    assert len(by_trial) == len(children), "a trial has two MLflow runs"
    return by_trial


def _csv_rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def _csv_steps(run_dir: Path) -> list[int]:
    return [int(row["step"]) for row in _csv_rows(run_dir)]


def _check_metric_steps(client, run, run_dir: Path) -> None:
    """MLflow holds exactly one step per metrics.csv row, for every key."""
    expected = _csv_steps(run_dir)
    for key in ("eval/return_mean", "charts/lambda", "buffer/size_e", "losses/critic"):
        steps = [m.step for m in client.get_metric_history(run.info.run_id, key)]
        assert sorted(steps) == expected, (key, steps, expected)


@pytest.mark.slow
def test_sweep_tracks_every_trial_retries_a_crash_and_reports_a_failing_one(ray_session, tmp_path, demos_dir):
    from harness.sweep.driver import SweepOptions, run_sweep

    crash_once = "asilfd_Hopper-v5_expert_ratio=0.25_s2"
    always = "asilfd_Hopper-v5_expert_ratio=0.5_s1"
    options = SweepOptions(storage=str(tmp_path / "results"), demos_dir=str(demos_dir), max_failures=1)
    ray_session.write_text(json.dumps({"once": [crash_once], "always": [always]}))
    try:
        outcome = run_sweep(str(write_sweep(tmp_path / "tiny.yaml")), options)
    finally:
        ray_session.unlink()
    sweep_dir = tmp_path / "results" / "tiny"
    assert set(outcome.failed) == {always} and "injected failure" in outcome.failed[always]
    assert len(outcome.finished) == 3 and not outcome.unfinished and outcome.exit_code == 1

    state = json.loads((sweep_dir / "sweep.json").read_text())
    assert state["budget"] == "tiny" and state["reduced"] is True and state["steps"] == 600
    assert {t["trial_id"]: t["status"] for t in state["trials"]} == {
        "asilfd_Hopper-v5_expert_ratio=0.25_s1": "finished", crash_once: "finished",
        always: "failed", "asilfd_Hopper-v5_expert_ratio=0.5_s2": "finished"}
    assert state["git_commit"] and state["packages"]["ray"] and state["wall_time"] > 0

    client = _mlflow(sweep_dir)
    runs = _children(client, sweep_dir)
    assert set(runs) == {t["trial_id"] for t in state["trials"]}
    for trial_id, run in runs.items():
        run_dir = sweep_dir / "trials" / trial_id
        meta = json.loads((run_dir / "trial.json").read_text())
        assert meta["trial_id"] == trial_id and meta["steps"] == 600 and meta["budget"] == "tiny"
        assert run.data.tags["variant"] == meta["variant"] and run.data.tags["seed"] == str(meta["seed"])
        assert run.data.params["params.hidden"] == "[16, 16]" and run.data.params["run.steps"] == "600"
        _check_metric_steps(client, run, run_dir)
        if trial_id == always:
            assert run.info.status == "FAILED" and "injected failure" in run.data.tags["error"]
            assert len(_csv_steps(run_dir)) == 1  # crashed at its first evaluation, twice
            continue
        assert run.info.status == "FINISHED"
        assert {a.path for a in client.list_artifacts(run.info.run_id)} == {"config.yaml", "actor.pt"}
        steps = _csv_steps(run_dir)
        assert len(steps) == 3 and steps[-1] == 600
    # The crashed trial was retried from its checkpoint (first episode end ≥ 300), not from
    # scratch: its first row (≈200) is still the one MLflow got before the crash, wall time and
    # all; the second (≈400) was logged, then replayed after the retry with the same return.
    run_dir = sweep_dir / "trials" / crash_once
    assert (run_dir / FAILED_ONCE_MARKER).exists()
    rows = _csv_rows(run_dir)
    run_id = runs[crash_once].info.run_id
    logged = {key: {m.step: m.value for m in client.get_metric_history(run_id, key)}
              for key in ("eval/return_mean", "charts/wall_time")}
    assert [logged["eval/return_mean"][int(r["step"])] for r in rows] == pytest.approx(
        [float(r["eval/return_mean"]) for r in rows])
    first, second = rows[0], rows[1]
    assert logged["charts/wall_time"][int(first["step"])] == pytest.approx(float(first["charts/wall_time"]))
    assert logged["charts/wall_time"][int(second["step"])] != pytest.approx(float(second["charts/wall_time"]))


@pytest.mark.slow
def test_killed_driver_resumes_and_every_trial_completes_once(ray_session, tmp_path, demos_dir):
    from harness.sweep.driver import SweepOptions, run_sweep

    sweep_file = write_sweep(tmp_path / "resume.yaml", name="resume", seeds=[1, 2, 3], variants=None,
                             budgets={"tiny": {**BUDGET, "steps": 800}})
    storage = tmp_path / "results"
    sweep_dir = storage / "resume"
    driver = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "sweep", str(sweep_file), "--storage", str(storage),
         "--demos-dir", str(demos_dir), "--max-concurrent", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        env={k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"},
    )
    trials = [f"asilfd_Hopper-v5_expert_s{s}" for s in (1, 2, 3)]

    def status(trial: str) -> dict:
        path = sweep_dir / "trials" / trial / "status.json"
        return json.loads(path.read_text()) if path.exists() else {"status": "new"}

    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            finished = [t for t in trials if status(t)["status"] == "finished"]
            started = [t for t in trials if status(t)["status"] == "running"]
            if finished and started:
                break
            assert driver.poll() is None, "the driver ended before it could be interrupted"
            time.sleep(0.2)
        else:
            pytest.fail("no trial finished in time")
    finally:
        os.killpg(driver.pid, signal.SIGKILL)  # the whole process group: driver, Ray, workers
        driver.wait()
    done_first = finished[0]
    before = (sweep_dir / "trials" / done_first / "metrics.csv").read_bytes()
    mtime = (sweep_dir / "trials" / done_first / "metrics.csv").stat().st_mtime_ns

    outcome = run_sweep(str(sweep_file), SweepOptions(storage=str(storage), resume=True, refresh=60))
    assert sorted(outcome.finished) == sorted(trials) and not outcome.failed and outcome.exit_code == 0
    metrics = sweep_dir / "trials" / done_first / "metrics.csv"
    assert metrics.read_bytes() == before and metrics.stat().st_mtime_ns == mtime  # not rerun
    client = _mlflow(sweep_dir)
    runs = _children(client, sweep_dir)
    assert set(runs) == set(trials)
    for trial_id, run in runs.items():
        assert run.info.status == "FINISHED"
        _check_metric_steps(client, run, sweep_dir / "trials" / trial_id)
        assert _csv_steps(sweep_dir / "trials" / trial_id)[-1] == 800
    state = json.loads((sweep_dir / "sweep.json").read_text())
    assert state["status"] == "finished" and len(state["launches"]) == 1  # the killed one never ended
    # A second resume has nothing left to do.
    again = run_sweep(str(sweep_file), SweepOptions(storage=str(storage), resume=True))
    assert sorted(again.finished) == sorted(trials)
    assert json.loads((sweep_dir / "sweep.json").read_text())["status"] == "finished"  # not left "running"
    with pytest.raises(SweepError, match="already holds sweep resume: continue it with --resume"):
        run_sweep(str(sweep_file), SweepOptions(storage=str(storage)))


def test_trial_and_run_ids_keep_the_rule_sweeps_were_started_with():
    """Run directories of sweeps started before the layout change are found by these ids."""
    assert grid.trial_id("asilfd", "Hopper-v5", "expert", "default", 10) == "asilfd_Hopper-v5_expert_s10"
    assert grid.trial_id("asilfd", "Hopper-v5", "expert", "ratio=0.5", 20) == "asilfd_Hopper-v5_expert_ratio=0.5_s20"
    assert grid.trial_id("redq", "Ant-v5", "/data/my demos/x.npz", "default", 1) == "redq_Ant-v5_x_s1"
    assert grid.trial_id("td3", "Hopper-v5", "minari:ns/hopper-v0", "a b", 3) == (
        "td3_Hopper-v5_minari-ns-hopper-v0_a-b_s3")
    assert safe_id(["asilfd", "Hopper-v5", demos_tag("minari:ns/hopper-v0"), "s10", "20260101-000000"]) == (
        "asilfd_Hopper-v5_minari-ns-hopper-v0_s10_20260101-000000")


def test_configurations_count_the_grid_as_expand_and_select_do(tmp_path):
    """--estimate's groups (``grid.configurations``) without building the grid: the same
    configurations, first trials and counts as the expanded grid, with and without --only."""
    from collections import Counter

    sweep = load_sweep(write_sweep(tmp_path / "g.yaml", algorithms=["asilfd", "td3"], demos=["expert", "mixed"],
                                   seeds=[1, 2, 3], variants={"gamma": [0.9, 0.99]}))
    trials = expand(sweep, "tiny")
    two = "trial=td3_Hopper-v5_none_gamma=0.9_s2+asilfd_Hopper-v5_expert_gamma=0.99_s3"
    for only in ([], ["seed=2+3,demos=mixed"], [two], ["algo=td3"]):
        picked = select(trials, parse_only(only))
        groups = grid.configurations(sweep, "tiny", only=parse_only(only))
        assert {(t.algo, t.task, t.variant): n for t, n in groups} == Counter((t.algo, t.task, t.variant)
                                                                              for t in picked), only
        firsts = {}
        for t in picked:
            firsts.setdefault((t.algo, t.task, t.variant), t)
        assert [t for t, _ in groups] == [firsts[t.algo, t.task, t.variant] for t, _ in groups]
    with pytest.raises(SweepError, match="the grid has 4 configurations .* more than 3"):
        grid.configurations(sweep, "tiny", limit=3)

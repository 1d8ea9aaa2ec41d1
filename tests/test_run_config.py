"""Discoverable parameters and the config round trip: `harness algos NAME`, `harness run
--dry-run`, and `harness run --config RUN_DIR/config.yaml` reproducing that run."""

from __future__ import annotations

import dataclasses
import re

import pytest
import yaml

from harness.cli import main
from harness.commands.algos import field_docs, parameter_rows
from harness.trial.registry import ALGORITHMS
from tests.test_cli import TINY, one_line_error, run_cli
from tests.test_trainer import metrics


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_algos_name_lists_every_parameter_with_its_default_and_meaning(capsys, name):
    config = ALGORITHMS[name].cls.Config
    code, out, _ = run_cli(capsys, "algos", name)
    assert code == 0 and out.startswith(f"{name}: {ALGORITHMS[name].description}")
    rows = parameter_rows(name)
    assert [r[0] for r in rows] == [f.name for f in dataclasses.fields(config)]
    for key, default, meaning in rows:
        assert meaning, f"{name}.{key} has no docstring"
        assert re.search(rf"^  {key} +{re.escape(default)}", out, re.M), key
        assert meaning in out


def test_docs_come_from_the_nearest_class_and_per_task_defaults_are_shown():
    from baselines.td3 import TD3Config

    # TD3 redefines num_critics with its own docstring; hidden keeps the base class's.
    docs = field_docs(TD3Config)
    assert docs["num_critics"] == "N: TD3's twin critics"
    assert docs["hidden"].startswith("hidden layer sizes of actor and critics")
    rows = {r[0]: r[1] for r in parameter_rows("asilfd")}
    assert rows["lambda_min"] == "0.2 (Hopper: 0.2, Walker2d: 0.1, HalfCheetah: 0, Ant: 0.1)"
    assert rows["ratio"] == "0.25"


def test_algos_unknown_name_suggests(capsys):
    code, _, err = run_cli(capsys, "algos", "A-SILfD")
    one_line_error(code, err, "unknown algorithm 'A-SILfD'", "Did you mean 'asilfd'")


def test_unknown_demo_set_suggests(capsys, tmp_path, demos_dir):
    code, _, err = run_cli(capsys, "run", "--demos", "expret", "--demos-dir", str(demos_dir), "--no-fetch",
                           "--out", str(tmp_path / "x"))
    one_line_error(code, err, "demos 'expret'", "Did you mean 'expert'")
    code, _, err = run_cli(capsys, "run", "--demos", "authors-mix", "--demos-dir", str(demos_dir), "--no-fetch",
                           "--out", str(tmp_path / "x"))
    one_line_error(code, err, "Did you mean 'authors_mix'")
    code, _, err = run_cli(capsys, "demos", "show", "expret", "--demos-dir", str(demos_dir))
    one_line_error(code, err, "no stored demo set 'expret'", "Did you mean 'expert'")


def test_dry_run_prints_the_config_a_run_writes_and_writes_nothing(capsys, tmp_path, demos_dir, monkeypatch):
    monkeypatch.chdir(tmp_path)
    options = ["run", "--demos-dir", str(demos_dir), "--steps", "120", "--eval-every", "60", "--eval-episodes", "1",
               "--threads", "1", "--task", "Walker2d-v5", "--no-progress", *TINY, "--set", "ratio=0.5"]
    code, out, _ = run_cli(capsys, *options, "--dry-run")
    assert code == 0 and list(tmp_path.iterdir()) == []
    assert out.startswith("# run directory: runs/asilfd_Walker2d-v5_expert_s10_")
    shown = yaml.safe_load(out)
    assert shown["params"]["ratio"] == 0.5 and shown["params"]["lambda_min"] == 0.1  # Walker2d's default
    code, _, _ = run_cli(capsys, *options, "--out", str(tmp_path / "real"))
    assert code == 0
    assert yaml.safe_load((tmp_path / "real" / "config.yaml").read_text()) == shown
    # A resumed run's dry run shows its config with the new budget.
    code, out, _ = run_cli(capsys, "run", "--resume", str(tmp_path / "real"), "--steps", "240", "--dry-run")
    assert code == 0 and yaml.safe_load(out) == {**shown, "run": {**shown["run"], "steps": 240}}


def test_config_of_a_run_reproduces_it(capsys, tmp_path, demos_dir):
    first = tmp_path / "first"
    code, _, _ = run_cli(capsys, "run", "--demos-dir", str(demos_dir), "--steps", "300", "--eval-every", "100",
                         "--eval-episodes", "1", "--threads", "1", "--seed", "4", "--out", str(first), "--no-progress",
                         *TINY, "--set", "ratio=0.5")
    assert code == 0
    code, _, _ = run_cli(capsys, "run", "--config", str(first / "config.yaml"), "--out", str(tmp_path / "again"),
                         "--no-progress")
    assert code == 0
    assert (tmp_path / "again" / "config.yaml").read_text() == (first / "config.yaml").read_text()
    rows = metrics(first)
    assert len(rows) == 3 and metrics(tmp_path / "again") == rows
    # Options beside --config win over the file.
    code, out, _ = run_cli(capsys, "run", "--config", str(first / "config.yaml"), "--seed", "5", "--dry-run")
    assert code == 0 and yaml.safe_load(out)["run"]["seed"] == 5


def test_config_with_run_keys_in_both_places_is_refused(capsys, tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("run: {task: Hopper-v5}\nseed: 3\n")
    code, _, err = run_cli(capsys, "run", "--config", str(config), "--dry-run")
    one_line_error(code, err, str(config), "not both", "'seed'")
    config.write_text("run: [1, 2]\n")
    code, _, err = run_cli(capsys, "run", "--config", str(config), "--dry-run")
    one_line_error(code, err, "'run' must be a mapping")


def test_main_exits_2_not_traceback_for_a_bad_config(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("params: 3\n")
    assert main(["run", "--config", str(config), "--dry-run"]) == 2

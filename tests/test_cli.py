"""`harness run` as a user types it: bad input gets one clear line and damages nothing."""

from __future__ import annotations

import numpy as np
import pytest

from harness.cli import main

TINY = ["--set", "hidden=[16,16]", "--set", "num_critics=2", "--set", "batch_size=16",
        "--set", "start_steps=50"]


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str, *needles: str) -> None:
    # The "run directory: ..." notice of a run that started is information, not part of the error.
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("run directory:")]
    assert code == 2, err
    assert len(lines) == 1, lines
    assert lines[0].startswith("harness: error:")
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def snapshot(path):
    return {p.relative_to(path): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture
def finished_run(tmp_path, demos_dir, capsys):
    out = tmp_path / "run"
    code, stdout, _ = run_cli(capsys, "run", "--demos-dir", str(demos_dir), "--steps", "120",
                              "--eval-every", "60", "--eval-episodes", "1", "--threads", "1",
                              "--out", str(out), "--no-progress", *TINY)
    assert code == 0 and "finished 120 steps" in stdout
    return out


def test_run_help_documents_every_option(capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    for option in ("--algo", "--task", "--demos", "--demos-dir", "--seed", "--steps", "--eval-every",
                   "--eval-episodes", "--checkpoint-every", "--threads", "--config", "--set",
                   "--out", "--resume"):
        assert option in text


def test_algos_lists_asilfd(capsys):
    code, out, _ = run_cli(capsys, "algos")
    assert code == 0 and out.startswith("asilfd")


def test_unknown_algorithm_suggests(capsys, tmp_path):
    code, _, err = run_cli(capsys, "run", "--algo", "asilf", "--out", str(tmp_path / "x"))
    one_line_error(code, err, "unknown algorithm 'asilf'", "Did you mean 'asilfd'", "Valid:")
    assert not (tmp_path / "x").exists()


def test_unknown_task_lists_valid_ones(capsys, tmp_path):
    code, _, err = run_cli(capsys, "run", "--task", "Hopper-v4", "--out", str(tmp_path / "x"))
    one_line_error(code, err, "unknown task 'Hopper-v4'", "Hopper-v5", "Ant-v5")
    assert not (tmp_path / "x").exists()


def test_unknown_config_key_lists_valid_ones(capsys, tmp_path, demos_dir):
    code, _, err = run_cli(capsys, "run", "--demos-dir", str(demos_dir), "--set", "ratioo=0.5",
                           "--out", str(tmp_path / "x"))
    one_line_error(code, err, "unknown key 'ratioo'", "Did you mean 'ratio'")
    config = tmp_path / "c.yaml"
    config.write_text("task: Hopper-v5\nstepz: 10\n")
    code, _, err = run_cli(capsys, "run", "--config", str(config), "--out", str(tmp_path / "y"))
    one_line_error(code, err, "unknown key 'stepz'", str(config))
    code, _, err = run_cli(capsys, "run", "--set", "ratio=lots", "--demos-dir", str(demos_dir),
                           "--out", str(tmp_path / "z"))
    one_line_error(code, err, "ratio", "'lots'")
    assert not any((tmp_path / d).exists() for d in "xyz")


@pytest.mark.parametrize("problem", ["wrong_task", "nan", "truncated", "not_npz", "pickle"])
def test_bad_demonstrations(capsys, tmp_path, demos_dir, problem):
    path = tmp_path / "demos.npz"
    walker = next((demos_dir / "opolo_expert").glob("*Walker2d*.npz"))
    hopper = next((demos_dir / "opolo_expert").glob("*Hopper*.npz"))
    if problem == "wrong_task":
        path.write_bytes(walker.read_bytes())
    else:
        with np.load(hopper) as f:
            arrays = {k: f[k] for k in ("obs", "actions", "rewards", "episode_returns")}
        if problem == "nan":
            arrays["actions"][5, 0] = np.nan
        if problem == "pickle":
            arrays["next_obs"] = np.array([{"x": 1}], dtype=object)
        np.savez(path, **arrays)
        if problem == "truncated":
            path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        if problem == "not_npz":
            path.write_text("obs,actions\n1,2\n")
    out = tmp_path / "run"
    code, _, err = run_cli(capsys, "run", "--demos", str(path), "--out", str(out))
    expected = {"wrong_task": "obs has shape", "nan": "NaN", "truncated": "truncated or corrupt",
                "not_npz": "not an .npz", "pickle": "pickle"}[problem]
    one_line_error(code, err, str(path), expected)
    assert not out.exists(), "nothing is written for a run that cannot start"


def test_existing_run_directory_is_not_overwritten(capsys, finished_run, demos_dir):
    before = snapshot(finished_run)
    code, _, err = run_cli(capsys, "run", "--demos-dir", str(demos_dir), "--out", str(finished_run))
    one_line_error(code, err, "already exists", "--resume")
    assert snapshot(finished_run) == before


@pytest.mark.parametrize(("setting", "message"), [
    ("be_policy=best_of", "be_policy 'best_of' is not one of"),
    ("buffer_capacity=0", "buffer_capacity must be at least 1"),
    ("exploration_noise=-0.1", "exploration_noise must be 0 or more"),
])
def test_invalid_parameter_values_fail_before_anything_is_written(capsys, tmp_path, demos_dir, setting, message):
    out = tmp_path / "run"
    code, _, err = run_cli(capsys, "run", "--demos-dir", str(demos_dir), "--set", setting, "--out", str(out))
    one_line_error(code, err, message)
    assert not out.exists()


def test_resume_refuses_options_it_would_ignore(capsys, finished_run):
    before = snapshot(finished_run)
    code, _, err = run_cli(capsys, "run", "--resume", str(finished_run), "--eval-every", "10", "--seed", "0")
    one_line_error(code, err, "only --steps may change", "--seed", "--eval-every")
    assert snapshot(finished_run) == before


def test_resume_on_something_that_is_not_a_run(capsys, tmp_path):
    code, _, err = run_cli(capsys, "run", "--resume", str(tmp_path))
    one_line_error(code, err, "is not a run directory", str(tmp_path))
    code, _, err = run_cli(capsys, "run", "--resume", str(tmp_path / "absent"))
    one_line_error(code, err, "is not a run directory")


def test_resume_with_a_corrupt_checkpoint_damages_nothing(capsys, finished_run):
    (finished_run / "checkpoint.pt").write_bytes(b"garbage")
    before = snapshot(finished_run)
    code, _, err = run_cli(capsys, "run", "--resume", str(finished_run), "--no-progress")
    one_line_error(code, err, "checkpoint", "cannot be read")
    assert snapshot(finished_run) == before


def test_resume_continues_with_a_larger_budget(capsys, finished_run):
    code, out, _ = run_cli(capsys, "run", "--resume", str(finished_run), "--steps", "180", "--no-progress")
    assert code == 0 and "finished 180 steps" in out
    steps = [line.split(",")[0] for line in (finished_run / "metrics.csv").read_text().splitlines()[1:]]
    assert steps[-1] == "180" and len(steps) == len(set(steps)), steps


def test_demos_larger_than_the_replay_buffer(capsys, tmp_path, demos_dir):
    code, _, err = run_cli(capsys, "run", "--algo", "redq_lfd", "--demos-dir", str(demos_dir),
                           "--set", "buffer_capacity=100", "--out", str(tmp_path / "r"), "--no-progress")
    one_line_error(code, err, "redq_lfd", "do not fit a buffer of capacity 100")

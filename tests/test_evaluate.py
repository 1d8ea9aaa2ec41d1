"""``harness eval``: the policy it loads, its seeded episodes, its video, its errors."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.commands.eval import evaluate, load_policy
from harness.core.errors import HarnessError
from harness.core.rundir import CHECKPOINT_FILE, write_status
from harness.core.tasks import get_task
from harness.trial.envs import make_env, run_episode
from harness.trial.trainer import Trainer
from tests.conftest import TINY_PARAMS
from tests.test_trainer import tiny_run, train

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def finished(tmp_path_factory, demos_dir) -> tuple[Path, Trainer]:
    run_dir = tmp_path_factory.mktemp("eval") / "run"
    return run_dir, train(tiny_run(demos_dir), run_dir)


def some_observations(task_name: str = "Hopper-v5", n: int = 20) -> np.ndarray:
    env = make_env(get_task(task_name))
    obs, _ = env.reset(seed=0)
    rows = [obs]
    for _ in range(n - 1):
        obs, *_ = env.step(env.action_space.sample())
        rows.append(obs)
    return np.array(rows)


def test_a_finished_run_gives_its_final_actor(finished):
    run_dir, trainer = finished
    policy = load_policy(run_dir)
    assert policy.source == run_dir / "actor.pt" and policy.step == 600
    assert policy.run == trainer.run and policy.params == trainer.params
    for obs in some_observations():
        np.testing.assert_array_equal(policy(obs), trainer.algo.act(obs, explore=False))


def test_an_unfinished_run_gives_the_policy_of_its_last_checkpoint(finished, tmp_path):
    run_dir, trainer = finished
    copy = tmp_path / "copy"  # Trainer.resume cuts metrics.csv back: keep the shared run intact
    copy.mkdir()
    for f in run_dir.iterdir():
        (copy / f.name).write_bytes(f.read_bytes())
    from_checkpoint = load_policy(copy, checkpoint=True)
    resumed = Trainer.resume(copy, progress=False)  # the checkpoint as the trainer reloads it
    assert from_checkpoint.source == copy / CHECKPOINT_FILE
    assert 0 < from_checkpoint.step == resumed.step < 600
    obs = some_observations()
    for o in obs:
        np.testing.assert_array_equal(from_checkpoint(o), resumed.algo.act(o, explore=False))
    assert not np.array_equal(from_checkpoint(obs[0]), trainer.algo.act(obs[0], explore=False))
    # A run marked running (stopped, or extended with --resume) falls back to its checkpoint
    # even though an older actor.pt is there.
    write_status(copy, "running", from_checkpoint.step)
    assert load_policy(copy).source == copy / CHECKPOINT_FILE


def test_a_checkpoint_of_td3_bc_folds_its_observation_normalisation_in(tmp_path, demos_dir):
    run = tiny_run(demos_dir, algo="td3_bc", steps=300, checkpoint_every=100)
    trainer = train(run, tmp_path / "r", params={**TINY_PARAMS, "pretrain_steps": 50})
    write_status(tmp_path / "r", "running", trainer.step)
    policy = load_policy(tmp_path / "r")
    resumed = Trainer.resume(tmp_path / "r", progress=False)
    assert policy.source.name == CHECKPOINT_FILE and np.any(resumed.algo.obs_std_np != 1.0)
    for obs in some_observations():
        np.testing.assert_allclose(policy(obs), resumed.algo.act(obs, explore=False), rtol=1e-5, atol=1e-6)


def test_episodes_are_seeded_seed_plus_k_and_repeat_exactly(finished):
    policy = load_policy(finished[0])
    task = get_task("Hopper-v5")
    a = evaluate(policy, task, episodes=3, seed=5)
    assert a.returns == evaluate(policy, task, episodes=3, seed=5).returns
    assert evaluate(policy, task, episodes=2, seed=6).returns == a.returns[1:]
    expected = run_episode(make_env(task), policy, 7)
    assert (a.returns[2], a.lengths[2]) == expected
    assert a.mean == pytest.approx(np.mean(a.returns)) and a.std == pytest.approx(np.std(a.returns))
    assert len(set(a.returns)) > 1


def test_every_step_can_be_a_frame_and_recording_changes_no_return(finished, tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="--video FILE.mp4 needs imageio-ffmpeg (a dependency)")
    policy = load_policy(finished[0])
    task = get_task("Hopper-v5")
    plain = evaluate(policy, task, episodes=2, seed=1)
    every = evaluate(policy, task, episodes=2, seed=1, video=tmp_path / "all.gif", video_fps=0)
    assert every.returns == plain.returns and every.frames == plain.lengths[0] and every.fps == 125


def test_the_command_prints_mean_std_and_every_return(finished, capsys):
    assert main(["eval", str(finished[0]), "--episodes", "3", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    returns = [float(x) for x in re.search(r"^returns: (.*)$", out, re.M).group(1).split()]
    mean, std = map(float, re.search(r"seeds 2\.\.4\): (\S+) ± (\S+)", out).groups())
    assert len(returns) == 3
    assert mean == pytest.approx(np.mean(returns), abs=0.1) and std == pytest.approx(np.std(returns), abs=0.1)
    assert "actor.pt (asilfd on Hopper-v5, step 600)" in out


def test_video_records_the_first_episode_headless(finished, tmp_path):
    import imageio.v2 as imageio

    pytest.importorskip("imageio_ffmpeg", reason="--video FILE.mp4 needs imageio-ffmpeg (a dependency)")
    video = tmp_path / "out" / "episode.mp4"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    done = subprocess.run([sys.executable, "-m", "harness.cli", "eval", str(finished[0]), "--episodes", "2",
                           "--video", str(video)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    first_length = int(re.search(r"^lengths: (\d+)", done.stdout, re.M).group(1))
    reader = imageio.get_reader(video)
    frames = [frame for frame in reader]
    # a frame every 4th step of Hopper's 125 Hz simulation (default 30 fps): real time at 31.25 fps
    assert len(frames) == math.ceil(first_length / 4) and frames[0].shape == (480, 480, 3)
    assert reader.get_meta_data()["fps"] == pytest.approx(31.25, abs=0.01)
    assert f"{first_length} steps, {len(frames)} frames at 31.25 fps" in done.stderr
    assert np.std(frames[0]) > 10, "a rendered scene, not a blank frame"
    assert not list(video.parent.glob(".*tmp*")), "no temporary file left"


def test_bad_input_gets_one_line_errors(finished, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    cases = [
        ([str(tmp_path)], "is not a run directory"),
        ([str(finished[0]), "--render"], "--render needs a display"),
        ([str(finished[0]), "--video", str(tmp_path / "x.avi")], "must end in .mp4 or .gif"),
        ([str(finished[0]), "--episodes", "0"], "--episodes must be in [1, 100000], got 0"),
    ]
    for argv, message in cases:
        assert main(["eval", *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    no_checkpoint = tmp_path / "fresh"
    no_checkpoint.mkdir()
    (no_checkpoint / "config.yaml").write_bytes((finished[0] / "config.yaml").read_bytes())
    with pytest.raises(HarnessError, match="has no checkpoint.pt yet"):
        load_policy(no_checkpoint)
    (no_checkpoint / CHECKPOINT_FILE).write_bytes(b"not a checkpoint")
    with pytest.raises(HarnessError, match="cannot be read"):
        load_policy(no_checkpoint)

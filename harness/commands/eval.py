"""``harness eval RUN_DIR``: a trained policy, evaluated, recorded or watched.

``load_policy(run_dir)`` gives the deterministic policy of a run directory as a callable
``obs → action``: its ``actor.pt`` once the run has finished, else the policy inside its latest
``checkpoint.pt`` (a run still training, stopped, or being extended with ``--resume``). Both are
read with ``torch.load(weights_only=True)``; a checkpoint is loaded into the run's algorithm so
that the actor comes out exactly as ``actor.pt`` would hold it (TD3+BC folds its observation
normalisation into the first layer there).

Evaluation episode ``k`` starts from ``env.reset(seed=seed + k)``; a video records episode 0,
the same episode the first return is from. Rendering is MuJoCo's offscreen renderer; without a
display the OpenGL backend defaults to EGL (``MUJOCO_GL=egl``; ``osmesa`` needs libOSMesa).
"""

from __future__ import annotations

import argparse
import io
import math
import os
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.core import validate
from harness.core.errors import HarnessError, reason
from harness.core.files import atomic_write_bytes, check_creatable
from harness.core.rundir import ACTOR_FILE, CHECKPOINT_FILE, CONFIG_FILE, read_status
from harness.core.tasks import TASKS, TaskSpec, get_task
from harness.trial.config import MAX_THREADS, SEED_MAX, RunConfig
from harness.trial.envs import make_env, run_episode
from harness.trial.registry import get_algo
from harness.trial.rundir_config import read_run_config

VIDEO_SUFFIXES = (".mp4", ".gif")
MAX_EPISODES = 100_000
"""the most episodes of one `harness eval` (up to 10⁸ environment steps)"""
VIDEO_FPS = 30.0
"""default frame rate of a video: a frame every 4th step of MuJoCo tasks simulated at 125 Hz.
Offscreen rendering without a GPU (Mesa's llvmpipe) is slow, a few frames per second on a
loaded 2-core AMD EPYC, 2026-12-14 (BENCHMARKS.md), so frames nobody would see are not rendered."""


@dataclass(frozen=True)
class Policy:
    """A run's deterministic policy, callable on one observation; says what it was loaded from."""

    actor: Any
    """the method's deployed actor (``Algorithm.deployed_actor``) holding the weights (CPU, eval mode)"""
    run: RunConfig
    """the run's configuration (its ``config.yaml``)"""
    params: Any
    """the algorithm's configuration"""
    source: Path
    """the file the weights came from: ``actor.pt`` or ``checkpoint.pt``"""
    step: int
    """environment steps the policy was trained for"""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            return self.actor(torch.as_tensor(obs, dtype=torch.float32)).numpy()


def load_policy(run_dir: Path | str, checkpoint: bool = False) -> Policy:
    """The policy of ``run_dir``: ``actor.pt`` of a finished run, else (or with ``checkpoint``)
    the latest ``checkpoint.pt``."""
    run_dir = Path(run_dir)
    run, params = read_run_config(run_dir)
    task = get_task(run.task)
    env = make_env(task)
    act_limit = float(env.action_space.high[0])
    env.close()
    status = read_status(run_dir)
    actor_file, checkpoint_file = run_dir / ACTOR_FILE, run_dir / CHECKPOINT_FILE
    use_actor = not checkpoint and status["status"] == "finished" and actor_file.is_file()
    source = actor_file if use_actor else checkpoint_file
    if not source.is_file():
        raise HarnessError(f"{run_dir} has no {CHECKPOINT_FILE} yet (nothing to evaluate before the first one)")
    state = validate.load_tensors(source, "weights file")
    cls = get_algo(run.algo).cls

    def actor_for(t: TaskSpec, limit: float) -> Any:
        """The deployed actor of task ``t`` holding the file's weights."""
        if use_actor:
            weights = state
        else:
            # The algorithm turns its full state into the deployable actor (TD3+BC's
            # normalisation folded in), so the actor matches what actor.pt would hold.
            algo = cls(t.obs_dim, t.act_dim, limit, params, run.seed, "cpu")
            algo.load_state_dict(state["algo"])
            weights = algo.actor_state_dict()
        actor = cls.deployed_actor(t.obs_dim, t.act_dim, limit, params)
        actor.load_state_dict(weights)
        return actor

    try:
        actor = actor_for(task, act_limit)
        step = int(status["step"]) if use_actor else int(state["loop"]["step"])
    except NOT_FITTING as e:
        trained_on = [t.env_id for t in TASKS.values() if t is not task and _fits(actor_for, t)]
        if trained_on:  # the weights' shapes say which task the run trained on
            raise HarnessError(f"{source} holds a policy for {' or '.join(trained_on)}, but {run_dir / CONFIG_FILE} "
                               f"says task {task.env_id}: was it edited? A run's task cannot change; put back "
                               f"task: {trained_on[0]}") from e
        raise HarnessError(f"{source} does not fit the run's {CONFIG_FILE}: {reason(e)}") from e
    return Policy(actor.eval(), run, params, source, step)


NOT_FITTING = (KeyError, RuntimeError, ValueError, TypeError)
"""what loading weights into networks of other shapes, or a state of another layout, raises"""


def _fits(actor_for: Callable[[TaskSpec, float], Any], task: TaskSpec) -> bool:
    try:
        actor_for(task, task.act_limit)
    except NOT_FITTING:
        return False
    return True


@dataclass
class Evaluation:
    """K deterministic episodes of one policy."""

    seed: int
    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    video: Path | None = None
    frames: int = 0
    """frames in the video"""
    fps: float = 0.0
    """the video's frame rate: the simulation's, divided by the steps between frames"""

    @property
    def mean(self) -> float:
        return float(np.mean(self.returns))

    @property
    def std(self) -> float:
        return float(np.std(self.returns))


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_display() -> None:
    if not has_display():
        raise HarnessError("--render needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
                           "record the episode with --video FILE.mp4 instead")


def evaluate(
    policy: Callable[[np.ndarray], np.ndarray],
    task: TaskSpec,
    episodes: int = 10,
    seed: int = 0,
    video: Path | None = None,
    render: bool = False,
    video_fps: float = VIDEO_FPS,
) -> Evaluation:
    """``episodes`` episodes from seeds ``seed, seed + 1, ...``; ``video`` records the first
    (a frame every ``round(simulation fps / video_fps)`` steps, so it plays in real time),
    ``render`` shows them all in a window."""
    if episodes < 1:
        raise HarnessError(f"--episodes must be at least 1, got {episodes}")
    if render:
        check_display()
    if video is not None:
        check_video_path(video)
        if not has_display():
            os.environ.setdefault("MUJOCO_GL", "egl")  # read when the first renderer is made
    render_mode = "human" if render else "rgb_array" if video is not None else None
    env = make_env(task, render_mode=render_mode)
    frames: list[np.ndarray] = []
    sim_fps = float(env.metadata.get("render_fps", 30))
    every = max(1, round(sim_fps / video_fps)) if video_fps > 0 else 1
    steps = 0

    def record(*_: Any) -> None:
        nonlocal steps
        if steps % every == 0:
            frames.append(env.render())
        steps += 1

    result = Evaluation(seed)
    try:
        for k in range(episodes):
            on_step = record if video is not None and k == 0 else None
            total, length = run_episode(env, policy, seed + k, on_step=on_step)
            result.returns.append(total)
            result.lengths.append(length)
    finally:
        env.close()
    if video is not None:
        result.video, result.frames, result.fps = video, len(frames), sim_fps / every
        write_video(video, frames, fps=result.fps)
    return result


def check_video_path(path: Path) -> None:
    """Refuse a video file that could not be written, before anything is rendered."""
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise HarnessError(f"--video {path}: the file must end in {' or '.join(VIDEO_SUFFIXES)}")
    if path.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError as e:
            raise HarnessError("--video FILE.mp4 needs imageio-ffmpeg: pip install imageio-ffmpeg "
                               "(or write a .gif)") from e
    check_creatable(path, "--video")
    if path.is_dir():
        raise HarnessError(f"--video {path} is a directory")
    folder = next(p for p in path.absolute().parents if p.exists())  # the parents missing are made later
    if not folder.is_dir():
        raise HarnessError(f"--video {path}: {folder} is not a directory")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise HarnessError(f"--video {path}: cannot write in {folder} ({e.strerror or reason(e)})") from e


def write_video(path: Path, frames: list[np.ndarray], fps: float) -> None:
    """The frames as a video, renamed into place only once complete. A write that fails raises
    ``OSError`` (a GIF is encoded in memory first) or ``HarnessError`` (ffmpeg could not finish
    the MP4): the encoders' own clean-up would otherwise print tracebacks when collected."""
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        buffer = io.BytesIO()
        imageio.mimsave(buffer, frames, format="GIF", duration=1000 / fps, loop=0)
        atomic_write_bytes(path, buffer.getvalue())
        return
    import imageio_ffmpeg

    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        # 480×480 frames need no resizing to ffmpeg's 16-pixel macro blocks. A full disk does not
        # always fail the writer (ffmpeg's exit status is not checked), so the file is read back.
        try:
            with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, ffmpeg_log_level="quiet") as writer:
                for frame in frames:
                    writer.append_data(frame)
            written = imageio_ffmpeg.count_frames_and_secs(tmp)[0]
        except (RuntimeError, OSError):  # ffmpeg died (its message names the command, not the cause)
            written = 0
        if written != len(frames):
            raise HarnessError(f"--video {path}: ffmpeg could not write the video ({written} of {len(frames)} "
                               f"frames readable; is {path.parent} full?); nothing was written")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


# ---------------------------------------------------------------------- the command
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run directory (harness run's --out)")
    parser.add_argument("--episodes", type=int, default=10, help="deterministic episodes (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="episode k starts from reset(seed=SEED+k) (default 0)")
    parser.add_argument("--checkpoint", action="store_true",
                        help="evaluate the latest checkpoint.pt even when actor.pt exists")
    parser.add_argument("--video", type=Path, metavar="FILE.mp4",
                        help="record the first episode (MuJoCo offscreen rendering; .mp4 or .gif)")
    parser.add_argument("--video-fps", type=float, default=VIDEO_FPS,
                        help=f"frames per second of the video, played in real time (default {VIDEO_FPS:g}; "
                        "0: every simulation step)")
    parser.add_argument("--render", action="store_true", help="show the episodes in a window (needs a display)")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")


def check_options(args: argparse.Namespace) -> None:
    """The options' ranges, before anything is loaded or rendered."""
    if not 1 <= args.threads <= MAX_THREADS:
        raise HarnessError(f"--threads must be in [1, {MAX_THREADS}], got {args.threads}")
    if not 1 <= args.episodes <= MAX_EPISODES:
        raise HarnessError(f"--episodes must be in [1, {MAX_EPISODES}], got {args.episodes}")
    if not 0 <= args.seed <= SEED_MAX - args.episodes + 1:  # episode k starts from seed + k
        raise HarnessError(f"--seed must be in [0, {SEED_MAX - args.episodes + 1}] with {args.episodes} "
                           f"episode(s), got {args.seed}")
    if not (math.isfinite(args.video_fps) and args.video_fps >= 0):
        raise HarnessError(f"--video-fps must be 0 (every simulation step) or a positive number of frames per "
                           f"second, got {args.video_fps:g}")


def main(args: argparse.Namespace) -> int:
    import torch

    check_options(args)
    torch.set_num_threads(args.threads)
    if args.render:
        check_display()  # before loading anything
    if args.video is not None:
        check_video_path(args.video)
    policy = load_policy(args.run_dir, checkpoint=args.checkpoint)
    task = get_task(policy.run.task)
    result = evaluate(policy, task, args.episodes, args.seed, video=args.video, render=args.render,
                      video_fps=args.video_fps)
    print(f"policy: {policy.source} ({policy.run.algo} on {task.env_id}, step {policy.step})")
    seeds = f"seed {args.seed}" if args.episodes == 1 else f"seeds {args.seed}..{args.seed + args.episodes - 1}"
    print(f"return over {args.episodes} episode(s) ({seeds}): {result.mean:.1f} ± {result.std:.1f}")
    print("returns: " + " ".join(f"{r:.1f}" for r in result.returns))
    print("lengths: " + " ".join(str(n) for n in result.lengths))
    if result.video is not None:
        print(f"video: {result.video} (episode 0: return {result.returns[0]:.1f}, {result.lengths[0]} steps, "
              f"{result.frames} frames at {result.fps:g} fps)",
              file=sys.stderr)
    return 0

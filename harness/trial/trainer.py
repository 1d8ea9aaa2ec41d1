"""The training loop: environment stepping, evaluation, metrics, checkpoints, resume.

The run directory's files are described in ``harness.core.rundir``.

Checkpoints are taken at episode boundaries (before the next ``reset``), at step 0 and then at
the first episode end after every ``checkpoint_every`` steps. At a boundary no episode is in
flight, so a checkpoint needs no simulator state: networks, optimizers, buffers, every random
generator (the environment's included), the counters and the number of metric rows written.
Resuming reloads it, cuts ``metrics.csv`` back to that many rows, and replays from there, so a
resumed run is the uninterrupted run, metric for metric.

A stop (SIGINT, SIGTERM, or ``request_stop`` from a sweep's trial) during online training is
taken at the next step, between two steps' updates, or between two evaluation episodes: the
trainer writes a checkpoint there and ``status.json`` with that step, then raises ``Interrupted``
(``harness run`` exits 130 or 143 saying what was saved and how to resume). Such a checkpoint can
fall inside an episode: it then also holds the episode in flight (the MuJoCo simulator's
integration state, the derived body positions the next step reads before it integrates, the time
limit's count, the observation and the return so far), so that the resumed run is again the
uninterrupted one, bit for bit. A second signal stops at once, keeping the last checkpoint. During
pre-training nothing can be saved yet: a signal stops at once there.
"""

from __future__ import annotations

import contextlib
import math
import pickle
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from algorithms.base import Algorithm, Demonstrations, RunningMeans, Transition
from algorithms.precision import update_precision
from harness.core import validate
from harness.core.errors import ConfigError, HarnessError
from harness.core.files import atomic_torch_save, remove_stale_temporaries
from harness.core.locks import FALLBACK_FILE, DirectoryLock
from harness.core.provenance import record_segment
from harness.core.rundir import (
    ACTOR_FILE,
    CHECKPOINT_FILE,
    CONFIG_FILE,
    METRICS_FILE,
    STATUS_FILE,
    MetricsLog,
    write_status,
)
from harness.core.tasks import TASKS, get_task
from harness.demos import ensure_demos
from harness.trial.config import RunConfig, resolve_run_precision
from harness.trial.device import resolve_device
from harness.trial.envs import EVALUATION_ENVS, make_env, run_episodes
from harness.trial.registry import get_algo
from harness.trial.rundir_config import read_run_config, write_config

PROGRESS_EVERY = 500
"""environment steps between ``on_progress`` calls"""
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""the signals a run stops on, after saving a checkpoint (``Interrupted``)"""
MUJOCO_DERIVED = ("xpos", "xquat", "cfrc_ext")
"""MjData fields outside MuJoCo's integration state that the tasks' ``step`` reads before
integrating (Ant's torso position for its forward reward); saved with an episode in flight"""


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal (or ``Trainer.request_stop``). ``checkpoint``: the checkpoint
    written at ``step`` before stopping, or None when none could be (during pre-training, or on a
    second signal); ``kept``: the step of the checkpoint the run resumes from (None: none yet)."""

    def __init__(self, signum: int, step: int, checkpoint: Path | None, kept: int | None):
        self.signum, self.step, self.checkpoint, self.kept = signum, step, checkpoint, kept
        super().__init__(self.saved())

    @property
    def exit_code(self) -> int:
        """The shell's code of a process its signal ended: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum

    @property
    def signal_name(self) -> str:
        try:
            return signal.Signals(self.signum).name
        except ValueError:
            return f"signal {self.signum}"

    def saved(self) -> str:
        """What was saved, in one line."""
        if self.checkpoint is not None:
            return (f"stopped by {self.signal_name} at step {self.step}: saved {self.checkpoint} and "
                    f"{STATUS_FILE} (step {self.step})")
        if self.kept is None:
            return (f"stopped by {self.signal_name} at step {self.step}, before the first checkpoint (during "
                    "pre-training): nothing was saved, so a resume starts the run over")
        return (f"stopped by {self.signal_name} at step {self.step} before a checkpoint could be written: the "
                f"last checkpoint (step {self.kept}) is kept, and a resume continues from it")


def first_line(error: Exception) -> str:
    """An exception's message cut to one line (torch's load errors run to several)."""
    return (str(error).strip().splitlines() or [type(error).__name__])[0]


class Stopwatch:
    """The run's training wall time (``elapsed``, carried over resumes) and its speed: steps
    per second over each segment between two evaluations."""

    def __init__(self) -> None:
        self.elapsed = 0.0
        self.start()

    def start(self) -> None:
        self._last = self._segment_start = time.perf_counter()
        self._segment_steps = 0

    def tick(self) -> None:
        self._segment_steps += 1

    def lap(self) -> float:
        """Add the time since the last lap to ``elapsed``; returns the time of this lap."""
        now = time.perf_counter()
        self.elapsed += now - self._last
        self._last = now
        return now

    def steps_per_second(self, now: float) -> float:
        """Over the segment ending at ``now``; a new segment starts there."""
        sps = self._segment_steps / max(now - self._segment_start, 1e-9)
        self._segment_start, self._segment_steps = now, 0
        return sps


def eval_seed(seed: int, evaluation: int, episode: int) -> int:
    """Evaluation episodes get their own seeds, independent of the training stream."""
    return int(np.random.SeedSequence([seed, evaluation, episode]).generate_state(1)[0])


PRETRAINED_EVALUATION = 2**32 - 1
"""the evaluation index (seed stream) of the policy evaluated right after an offline phase; no
run reaches it, so the online evaluations keep their seeds whether or not it happened"""


class Trainer:
    """Trains one algorithm on one task and keeps its run directory.

    ``on_evaluation(row)`` is called after every metrics row, ``on_checkpoint(path, step)``
    after every checkpoint, ``on_progress(step)`` every ``PROGRESS_EVERY`` steps (the sweep runner
    reports all three to Ray Tune; the last keeps its live step column moving).

    ``train`` stops on SIGINT and SIGTERM when it runs in the main thread; elsewhere (a sweep's
    trial) ``request_stop`` asks for the same stop (module docstring).
    """

    def __init__(
        self,
        run: RunConfig,
        params: Any,
        run_dir: Path,
        progress: bool = True,
        on_evaluation: Callable[[dict[str, Any]], None] | None = None,
        on_checkpoint: Callable[[Path, int], None] | None = None,
        on_progress: Callable[[int], None] | None = None,
    ):
        self.device = resolve_device(run.device)
        run = resolve_run_precision(run, self.device.type)
        self.run, self.params, self.run_dir = run, params, Path(run_dir)
        self.task = get_task(run.task)
        self.entry = get_algo(run.algo)
        self.progress = progress
        self.on_evaluation = on_evaluation
        self.on_checkpoint = on_checkpoint
        self.on_progress = on_progress
        torch.set_num_threads(run.threads)
        # Adam's second moments of tiny gradients become denormal floats, which x86 CPUs handle
        # far slower than normal ones; flushing them to zero made the default step ~4% faster
        # (BENCHMARKS.md). Every run does it, so runs stay reproducible and resumable.
        torch.set_flush_denormal(True)
        self.env = make_env(self.task)
        # The evaluation episodes run together, one batched policy call per step (``run_episodes``).
        self.eval_envs = [make_env(self.task) for _ in range(min(run.eval_episodes, EVALUATION_ENVS))]
        act_limit = float(self.env.action_space.high[0])
        try:
            self.algo: Algorithm = self.entry.cls(
                self.task.obs_dim, self.task.act_dim, act_limit, params, run.seed, self.device
            )
        except (MemoryError, RuntimeError) as e:  # numpy's and torch's allocation failures
            if isinstance(e, RuntimeError) and "allocate" not in str(e):
                raise
            raise HarnessError(f"{run.algo}'s buffers and networks do not fit in memory with these "
                               f"params ({first_line(e)}); lower buffer_capacity, num_critics or hidden") from e
        if run.compile:
            try:
                self.algo.compile_update()
            except ValueError as e:
                raise ConfigError(f"--compile: {e}") from e
        self.metrics = MetricsLog(self.run_dir / METRICS_FILE)
        # Loop state (all of it goes into the checkpoint).
        self.step = 0
        self.episodes = 0
        self.evaluations = 0
        self.next_eval = run.eval_every
        self.next_checkpoint = 0
        self.clock = Stopwatch()
        self.checkpoint_time = 0.0  # seconds spent writing checkpoints since the last metrics row
        self.losses = RunningMeans()
        self.episode_return = 0.0
        self.train_returns: list[float] = []
        self.pretrain_metrics: dict[str, float] = {}
        self.last_eval_return = math.nan
        self.demos: Demonstrations | None = None  # loaded on first need; only pretrain uses them
        self.lock: DirectoryLock | None = None  # held from create / resume until train() ends
        self.obs: np.ndarray | None = None
        """the observation of the episode in flight (None at an episode boundary, before the reset)"""
        self.stop_signal: int | None = None
        """set by a signal or ``request_stop``: the run stops at its next step"""
        self.online = False  # past pre-training: a stop can be saved
        self.checkpoint_step: int | None = None  # the step of the last checkpoint written or loaded

    # ------------------------------------------------------------------ construction
    @classmethod
    def create(cls, run: RunConfig, overrides: dict[str, Any], run_dir: Path,
               demos: Demonstrations | None = None, **kwargs) -> Trainer:
        """A new run in a new (or empty) directory. ``demos``: the run's demonstrations, already
        loaded (a sweep's driver ships them to its workers); None loads them here."""
        run_dir = Path(run_dir)
        if run_dir.exists() and holds_files(run_dir):
            raise HarnessError(
                f"run directory {run_dir} already exists and is not empty; "
                "resume it with --resume or choose another --out"
            )
        task = get_task(run.task)
        entry = get_algo(run.algo)
        params = entry.make_config(task, overrides)
        resolve_device(run.device)  # a device the host lacks fails before any demo is fetched
        # Bad demonstrations fail here, before anything is written.
        if demos is None and entry.cls.uses_demos:
            demos = load_run_demos(run)
        trainer = cls(run, params, run_dir, **kwargs)  # builds the algorithm: its errors come first too
        trainer.demos = demos
        run_dir.mkdir(parents=True, exist_ok=True)
        trainer.lock = DirectoryLock(run_dir, "run directory").acquire()
        if holds_files(run_dir):  # another `harness run --out` got there first
            raise HarnessError(f"run directory {run_dir} was filled by another process meanwhile; choose another --out")
        write_config(run_dir, trainer.run, params)  # with the precision "auto" resolved to
        return trainer

    @classmethod
    def resume(cls, run_dir: Path, steps: int | None = None, demos: Demonstrations | None = None,
               **kwargs) -> Trainer:
        """Reopen a run directory; ``steps`` extends (or restates) the run's budget; ``demos`` as
        for ``create`` (only a run that died before pre-training needs them)."""
        if not Path(run_dir).is_dir():
            raise HarnessError(f"{run_dir} is not a run directory (no {CONFIG_FILE} in it)")
        lock = DirectoryLock(run_dir, "run directory").acquire()  # one writer: rows never interleave
        remove_stale_temporaries(Path(run_dir))  # of a checkpoint write that was killed
        run, params = read_run_config(run_dir)
        if steps is not None:
            run = replace(run, steps=steps)
        trainer = cls(run, params, Path(run_dir), **kwargs)
        trainer.demos = demos
        trainer.lock = lock
        checkpoint = Path(run_dir) / CHECKPOINT_FILE
        if checkpoint.exists():
            trainer.load_checkpoint(checkpoint)  # fails before anything is rewritten
        else:
            trainer.metrics.truncate(0)  # died before its first checkpoint: start over
        if steps is not None:
            write_config(Path(run_dir), trainer.run, params)
        return trainer

    # ------------------------------------------------------------------ the loop
    def train(self) -> dict[str, Any]:
        """Pre-train (a new run), then the online loop: act, store, update every step; at an
        episode end, evaluate and checkpoint when they are due. A stop raises ``Interrupted``
        after saving (module docstring)."""
        try:
            with self.stop_signals():
                return self._train()
        finally:
            if self.lock is not None:
                self.lock.release()

    def request_stop(self, signum: int = signal.SIGINT) -> None:
        """Stop at the next step, saving a checkpoint there (callable from any thread)."""
        if self.stop_signal is None:
            self.stop_signal = signum

    @contextlib.contextmanager
    def stop_signals(self):
        """SIGINT and SIGTERM handled while training, in the main thread (signals can only be
        caught there; a signal the process ignores stays ignored)."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}
        for s, handler in previous.items():
            if handler is not signal.SIG_IGN:
                signal.signal(s, self._on_signal)
        try:
            yield
        finally:
            for s, handler in previous.items():
                if handler is not signal.SIG_IGN:
                    signal.signal(s, handler if handler is not None else signal.SIG_DFL)

    def _on_signal(self, signum: int, frame: Any) -> None:
        if self.online and self.stop_signal is None:
            self.stop_signal = signum  # taken at the next step (``stop_point``)
            return
        # pre-training (nothing to save), or a second signal: stop at once
        raise Interrupted(signum, self.step, None, self.checkpoint_step)

    def stop_point(self) -> None:
        """Where a requested stop is taken: save a checkpoint and raise ``Interrupted``. Within an
        episode the episode is saved too; where the environment cannot be saved mid-episode
        (not MuJoCo) the stop waits for the episode's end."""
        if self.stop_signal is None or not self.online:
            return
        episode = None
        if self.obs is not None:
            episode = self.episode_state()
            if episode is None:
                return
        self.clock.lap()
        path = self.save_checkpoint(episode=episode)
        raise Interrupted(self.stop_signal, self.step, path, self.step)

    def _train(self) -> dict[str, Any]:
        write_status(self.run_dir, "running", self.step)
        record_segment(self.run_dir, self.step, self.run.precision, self.run.threads, str(self.device))
        if self.step == 0 and self.episodes == 0 and not (self.run_dir / CHECKPOINT_FILE).exists():
            self.pretrain()
        self.bar = tqdm(total=self.run.steps, initial=self.step, disable=not self.progress,
                        unit="step", dynamic_ncols=True, desc=f"{self.run.algo} {self.run.task}")
        self.clock.start()
        self.checkpoint_time = 0.0  # pre-training's checkpoint is outside wall_time: not counted
        self.online = True
        if self.obs is None:  # not resumed inside an episode
            self.at_boundary()  # an evaluation a stop cut short (resumed), else nothing is due
            self.obs, _ = self.env.reset(seed=self.run.seed if self.episodes == 0 else None)
        while self.step < self.run.steps:
            self.stop_point()
            transition = self.act(self.obs)
            self.store(transition)
            self.update()
            self.obs = transition.next_obs
            if self.step % 100 == 0:
                self.bar.update(self.step - self.bar.n)
            if self.on_progress is not None and self.step % PROGRESS_EVERY == 0:
                self.on_progress(self.step)
            if not (transition.terminated or transition.truncated):
                continue
            self.end_episode()
            self.obs = None
            self.at_boundary()
            self.obs, _ = self.env.reset()
        self.bar.update(self.step - self.bar.n)
        now = self.clock.lap()
        rows = self.metrics.read()
        evaluated_here = rows and rows[-1]["step"] == str(self.step)  # the last episode ended on it
        final = rows[-1] if evaluated_here else self.evaluate(sps=self.clock.steps_per_second(now))
        self.online = False  # the run's results are complete: a signal now stops at once
        self.bar.set_postfix(self.postfix())
        self.bar.close()
        atomic_torch_save(self.algo.actor_state_dict(), self.run_dir / ACTOR_FILE)
        write_status(self.run_dir, "finished", self.step)
        return final

    def at_boundary(self) -> None:
        """An episode's end (before the next reset): the evaluation and checkpoint when due,
        and a stop that waited for it."""
        if self.step >= self.next_eval:
            self.scheduled_evaluation()
            self.bar.set_postfix(self.postfix(), refresh=False)
        if self.step >= self.next_checkpoint:
            self.clock.lap()
            self.save_checkpoint()
        self.stop_point()

    def pretrain(self) -> None:
        """The algorithm's offline phase on the demos (a no-op for most), then checkpoint 0."""
        if self.demos is None and self.algo.uses_demos:
            self.demos = load_run_demos(self.run)
        try:
            with update_precision(self.device, self.run.precision):
                self.pretrain_metrics = self.algo.pretrain(self.demos)
        except ValueError as e:  # e.g. more demonstrations than the replay buffer holds
            raise HarnessError(f"pre-training {self.run.algo} on demos {self.run.demos!r}: {e}") from e
        if getattr(self.algo, "pretrain_steps_done", 0) > 0:  # an offline phase trained the policy:
            # its return is where online training starts (AWAC's drop, IQL's plateau, BC's level)
            self.pretrain_metrics["eval_return"] = float(np.mean(self.evaluation_returns(PRETRAINED_EVALUATION)))
        self.save_checkpoint()

    def act(self, obs: np.ndarray) -> Transition:
        """One exploring step in the environment."""
        action = self.algo.act(obs, explore=True)
        next_obs, reward, terminated, truncated, _ = self.env.step(action)
        self.step += 1
        self.clock.tick()
        return Transition(obs, action, float(reward), next_obs, bool(terminated), bool(truncated))

    def store(self, transition: Transition) -> None:
        self.algo.observe(transition)
        self.episode_return += transition.reward

    def update(self) -> None:
        """The algorithm's gradient steps for this environment step; losses are averaged per evaluation."""
        with update_precision(self.device, self.run.precision):
            self.losses.add(self.algo.update())

    def end_episode(self) -> None:
        """The episode boundary: B_e admission (A-SILfD) and the training-return log."""
        self.algo.end_episode()
        self.episodes += 1
        self.train_returns.append(self.episode_return)
        self.episode_return = 0.0

    def scheduled_evaluation(self) -> None:
        """The evaluation due since ``next_eval``; the next falls on the following multiple of
        ``eval_every`` (one, however many were passed during a long episode)."""
        now = self.clock.lap()
        self.evaluate(sps=self.clock.steps_per_second(now))
        self.next_eval += self.run.eval_every * (1 + (self.step - self.next_eval) // self.run.eval_every)

    def postfix(self) -> dict[str, str]:
        """The progress bar's fields: the last evaluation, and the method's ``PROGRESS`` stats."""
        stats = self.algo.stats()
        out = {"eval": f"{self.last_eval_return:.0f}"}
        for key, (label, spec) in self.algo.PROGRESS.items():
            if key in stats:
                out[label] = format(stats[key], spec)
        return out

    # ------------------------------------------------------------------ evaluation
    def evaluation_returns(self, evaluation: int) -> list[float]:
        """The deterministic policy's return in each of ``eval_episodes`` episodes of its own seeds,
        played together: each return is the one its episode gives alone."""
        seeds = [eval_seed(self.run.seed, evaluation, episode) for episode in range(self.run.eval_episodes)]
        # A stop is taken between steps: nothing of this evaluation is kept yet, it reruns on resume.
        return run_episodes(self.eval_envs, self.algo.evaluation_actions, seeds, between_steps=self.stop_point)

    def evaluate(self, sps: float) -> dict[str, Any]:
        started = time.perf_counter()
        returns = self.evaluation_returns(self.evaluations)
        eval_time = time.perf_counter() - started
        self.evaluations += 1
        self.last_eval_return = float(np.mean(returns))
        row: dict[str, Any] = {
            "step": self.step,
            "episodes": self.episodes,
            "eval/return_mean": self.last_eval_return,
            "eval/return_std": float(np.std(returns)),
            "charts/train_return": float(np.mean(self.train_returns)) if self.train_returns else math.nan,
            **self.losses.means(),
            **self.algo.stats(),
            **{f"pretrain/{k}": v for k, v in self.pretrain_metrics.items()},
            "charts/wall_time": self.clock.elapsed,
            "charts/sps": sps,
            # where a long trial's time goes, row by row: this evaluation, and the checkpoints
            # written since the previous row (both inside wall_time)
            "charts/eval_time": eval_time,
            "charts/checkpoint_time": self.checkpoint_time,
        }
        self.losses, self.train_returns, self.checkpoint_time = RunningMeans(), [], 0.0
        self.check_finite(row)
        self.metrics.append(row)
        if self.on_evaluation is not None:
            self.on_evaluation(row)
        return row

    def check_finite(self, row: dict[str, Any]) -> None:
        """A diverged run stops here: its metrics and last checkpoint stay those of the last good
        evaluation, and ``status.json`` says failed, with the reason."""
        bad = next((k for k, v in row.items() if k.startswith(("eval/", "losses/"))
                    and isinstance(v, (float, np.floating)) and not math.isfinite(v)), None)
        if bad is None:
            return
        error = (f"run {self.run_dir} diverged: {bad} is {row[bad]} at step {self.step}; the last good "
                 f"checkpoint is kept (status failed)")
        write_status(self.run_dir, "failed", self.step, error)
        raise HarnessError(error)

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, episode: dict[str, Any] | None = None) -> Path:
        """The checkpoint of now: at an episode boundary (the next due one scheduled after it),
        or with ``episode`` (``episode_state``) inside one, where a stop is taken."""
        next_checkpoint = self.next_checkpoint if episode is not None else self.step + self.run.checkpoint_every
        state = {
            "algo": self.algo.state_dict(),
            "env_rng": self.env.unwrapped.np_random.bit_generator.state,
            "loop": {
                "step": self.step,
                "episodes": self.episodes,
                "evaluations": self.evaluations,
                "next_eval": self.next_eval,
                "wall_time": self.clock.elapsed,
                "loss_sums": self.losses.plain_sums(),
                "loss_counts": dict(self.losses.counts),
                "train_returns": list(self.train_returns),
                "pretrain_metrics": dict(self.pretrain_metrics),
                "last_eval_return": self.last_eval_return,
                "metric_rows": self.metrics.rows,
                "next_checkpoint": next_checkpoint,
            },
        }
        if episode is not None:
            state["loop"]["episode"] = episode
        path = self.run_dir / CHECKPOINT_FILE
        started = time.perf_counter()
        atomic_torch_save(state, path)
        self.checkpoint_time += time.perf_counter() - started
        write_status(self.run_dir, "running", self.step)  # sweeps and reports read progress here
        self.next_checkpoint = next_checkpoint
        self.checkpoint_step = self.step
        if self.on_checkpoint is not None:
            self.on_checkpoint(path, self.step)
        return path

    def load_checkpoint(self, path: Path) -> None:
        try:
            state = torch.load(path, weights_only=True)  # never unpickles arbitrary objects
        except pickle.UnpicklingError as e:  # torch's message advises weights_only=False: never
            raise HarnessError(f"checkpoint {path} cannot be read: it is not a checkpoint of tensors and plain "
                               "values (checkpoints are untrusted: nothing in them is unpickled)") from e
        except Exception as e:
            raise HarnessError(f"checkpoint {path} cannot be read: {first_line(e)}") from e
        # Every value is checked before any is used, and the metrics are cut back only then: a
        # resume that cannot proceed leaves the run directory as it was.
        where = f"checkpoint {path}"
        try:
            loop = validate.mapping(state["loop"], f"{where}: loop")
            step = validate.integer(loop["step"], f"{where}: step")
            episodes = validate.integer(loop["episodes"], f"{where}: episodes", high=step)
            evaluations = validate.integer(loop["evaluations"], f"{where}: evaluations")
            next_eval = validate.integer(loop["next_eval"], f"{where}: next_eval", low=1)
            wall_time = validate.number(loop["wall_time"], f"{where}: wall_time", low=0.0)
            loss_sums = {k: validate.number(v, f"{where}: loss_sums[{k!r}]", allow_nan=True)
                         for k, v in validate.mapping(loop["loss_sums"], f"{where}: loss_sums").items()}
            loss_counts = {k: validate.integer(v, f"{where}: loss_counts[{k!r}]")
                           for k, v in validate.mapping(loop["loss_counts"], f"{where}: loss_counts").items()}
            train_returns = [validate.number(v, f"{where}: train_returns")
                             for v in validate.sequence(loop["train_returns"], f"{where}: train_returns")]
            pretrain_metrics = {k: validate.number(v, f"{where}: pretrain_metrics[{k!r}]", allow_nan=True)
                                for k, v in validate.mapping(loop["pretrain_metrics"],
                                                             f"{where}: pretrain_metrics").items()}
            last_eval_return = validate.number(loop["last_eval_return"], f"{where}: last_eval_return",
                                               allow_nan=True)
            metric_rows = validate.integer(loop["metric_rows"], f"{where}: metric_rows", high=self.metrics.rows)
            # checkpoints from before the key: the next one falls checkpoint_every after this one
            next_checkpoint = validate.integer(loop.get("next_checkpoint", step + self.run.checkpoint_every),
                                               f"{where}: next_checkpoint")
            episode = self.checked_episode(loop["episode"], f"{where}: episode") if "episode" in loop else None
            env_rng = state["env_rng"]
            # on a scratch generator first: a bad state must fail before the algorithm is touched
            type(self.env.unwrapped.np_random.bit_generator)().state = env_rng
            self.algo.load_state_dict(state["algo"])
        except validate.CorruptFile as e:
            raise HarnessError(f"{e} (in {self.metrics.path.name}: {self.metrics.rows} rows); "
                               "nothing was changed") from e
        except (KeyError, IndexError, RuntimeError, ValueError, TypeError, AttributeError) as e:
            trained_on = tasks_of_actor(state)
            if trained_on and self.task.env_id not in trained_on:
                raise HarnessError(f"{where} holds a policy for {' or '.join(trained_on)}, but {CONFIG_FILE} says "
                                   f"task {self.task.env_id}: was it edited? A run's task cannot change; put back "
                                   f"task: {trained_on[0]} (nothing was changed)") from e
            raise HarnessError(f"{where} does not fit this run's config: {first_line(e)}; "
                               "nothing was changed") from e
        self.step, self.episodes, self.evaluations, self.next_eval = step, episodes, evaluations, next_eval
        self.clock.elapsed = wall_time
        self.losses = RunningMeans(loss_sums, loss_counts)
        self.train_returns, self.pretrain_metrics = train_returns, pretrain_metrics
        self.last_eval_return = last_eval_return
        self.metrics.truncate(metric_rows)
        # The next checkpoint comes at the same boundary as in an uninterrupted run.
        self.next_checkpoint = next_checkpoint
        self.checkpoint_step = step
        # Seed once (gymnasium needs a first seeded reset), then restore the stream.
        self.env.reset(seed=self.run.seed)
        self.env.unwrapped.np_random.bit_generator.state = env_rng
        if episode is not None:  # a stop inside an episode: the loop continues that episode
            self.restore_episode(episode)

    # ------------------------------------------------------------------ an episode in flight
    def episode_state(self) -> dict[str, Any] | None:
        """The episode in flight, as a checkpoint holds it; None where the environment is not a
        MuJoCo one (its state cannot be saved: a stop waits for the episode's end)."""
        import mujoco

        sim = self.env.unwrapped
        limit = time_limit(self.env)
        if not (hasattr(sim, "model") and hasattr(sim, "data")) or limit is None or self.obs is None:
            return None
        physics = np.empty(mujoco.mj_stateSize(sim.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(sim.model, sim.data, physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        return {
            "obs": torch.from_numpy(np.array(self.obs)),
            "return": float(self.episode_return),
            "elapsed_steps": int(limit._elapsed_steps),
            "mujoco": {"state": torch.from_numpy(physics),
                       **{name: torch.from_numpy(np.array(getattr(sim.data, name))) for name in MUJOCO_DERIVED}},
        }

    def checked_episode(self, episode: Any, where: str) -> dict[str, Any]:
        """A checkpoint's episode in flight with every value checked against this run's task."""
        import mujoco

        episode = validate.mapping(episode, where)
        sim = self.env.unwrapped
        if not (hasattr(sim, "model") and hasattr(sim, "data")) or time_limit(self.env) is None:
            raise validate.CorruptFile(f"{where}: this run's environment cannot continue an episode")
        physics = validate.mapping(episode["mujoco"], f"{where}: mujoco")
        shapes = {"state": (mujoco.mj_stateSize(sim.model, mujoco.mjtState.mjSTATE_INTEGRATION),),
                  **{name: getattr(sim.data, name).shape for name in MUJOCO_DERIVED}}
        arrays = {}
        for name, shape in shapes.items():
            value = physics[name]
            if (not isinstance(value, torch.Tensor) or value.dtype != torch.float64
                    or tuple(value.shape) != tuple(shape)):
                raise validate.CorruptFile(f"{where}: mujoco.{name} is not a float64 array of shape {tuple(shape)}")
            arrays[name] = value.contiguous().numpy()
        obs = episode["obs"]
        if not isinstance(obs, torch.Tensor) or not obs.is_floating_point() or tuple(obs.shape) != (self.task.obs_dim,):
            raise validate.CorruptFile(f"{where}: obs is not an observation of {self.task.env_id}")
        return {"obs": obs.numpy(), "return": validate.number(episode["return"], f"{where}: return"),
                "elapsed_steps": validate.integer(episode["elapsed_steps"], f"{where}: elapsed_steps",
                                                  high=self.task.max_episode_steps),
                "mujoco": arrays}

    def restore_episode(self, episode: dict[str, Any]) -> None:
        """Put the episode of ``checked_episode`` back into the environment (after its reset)."""
        import mujoco

        sim = self.env.unwrapped
        mujoco.mj_setState(sim.model, sim.data, episode["mujoco"]["state"], mujoco.mjtState.mjSTATE_INTEGRATION)
        for name in MUJOCO_DERIVED:
            getattr(sim.data, name)[...] = episode["mujoco"][name]
        time_limit(self.env)._elapsed_steps = episode["elapsed_steps"]
        self.obs = episode["obs"].copy()
        self.episode_return = episode["return"]


def time_limit(env: Any) -> Any:
    """The ``TimeLimit`` wrapper of ``env`` (None if it has none)."""
    from gymnasium.wrappers import TimeLimit

    while env is not None:
        if isinstance(env, TimeLimit):
            return env
        env = getattr(env, "env", None)
    return None


def tasks_of_actor(state: Any) -> list[str]:
    """The tasks whose observation size the checkpoint's actor takes (its first weight's input
    width); [] where the checkpoint holds no such weight."""
    try:
        first = next(w for w in state["algo"]["actor"].values() if isinstance(w, torch.Tensor) and w.dim() == 2)
    except (KeyError, TypeError, AttributeError, StopIteration):
        return []
    return [t.env_id for t in TASKS.values() if t.obs_dim == first.shape[1]]


def holds_files(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds anything but its lock file (NFS, ``harness.core.locks``)."""
    return any(p.name != FALLBACK_FILE for p in run_dir.iterdir())


def load_run_demos(run: RunConfig) -> Demonstrations | None:
    """The run's demonstrations (``demos: none`` gives None); a missing set of the paper's is
    fetched first unless ``run.fetch_demos`` is off (``harness.demos.ensure_demos``)."""
    if run.demos == "none":
        return None
    demos_dir = Path(run.demos_dir) if run.demos_dir else None
    return ensure_demos(run.demos, get_task(run.task), demos_dir, fetch=run.fetch_demos)


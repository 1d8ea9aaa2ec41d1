"""Batches drawn on the device (the GPU path): each buffer's mirror holds what the host buffer
holds through wrap-around, rebuilds and checkpoints, and a run drawing its batches that way is
reproducible and resumes exactly. On CPU the path is forced through ``DEVICE_REPLAY``."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from algorithms import buffers, off_policy
from algorithms.base import Transition
from algorithms.buffers import BATCH_FIELDS, ExperienceBuffer, ExperienceBufferConfig, ReplayBuffer
from harness.trial.trainer import Trainer
from tests.test_trainer import metrics, tiny_run, train

CPU = torch.device("cpu")


def transition(rng: np.random.Generator, obs_dim: int = 3, act_dim: int = 2) -> Transition:
    return Transition(rng.normal(size=obs_dim).astype(np.float32), rng.normal(size=act_dim).astype(np.float32),
                      float(rng.normal()), rng.normal(size=obs_dim).astype(np.float32), bool(rng.random() < 0.2))


def rows(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    ts = [transition(rng) for _ in range(n)]
    return {"obs": np.stack([t.obs for t in ts]), "actions": np.stack([t.action for t in ts]),
            "rewards": np.array([t.reward for t in ts], np.float32), "next_obs": np.stack([t.next_obs for t in ts]),
            "terminals": np.array([t.terminated for t in ts], np.float32), "is_demo": np.zeros(n, np.bool_)}


def assert_mirrored(buffer: ReplayBuffer, rng: np.random.Generator) -> None:
    idx = rng.integers(0, len(buffer), size=50)
    host, device = buffer.gather(idx), buffer.on(CPU).gather(torch.as_tensor(idx))
    for name in BATCH_FIELDS:
        assert device[name].shape == host[name].shape and device[name].dtype == torch.float32, name
        assert torch.equal(device[name], torch.from_numpy(host[name])), name


@pytest.fixture(params=[4096, 2], ids=["room", "growing"])
def mirror_rows(request, monkeypatch):
    monkeypatch.setattr(buffers, "MIRROR_ROWS", request.param)  # 2: it outgrows its rows again and again


def test_the_mirror_holds_what_the_buffer_holds_through_wraparound_and_checkpoints(mirror_rows):
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(3, 2, capacity=7)
    for step in range(1, 20):  # one row at a time, wrapping around twice
        buffer.add(transition(rng))
        if step % 3 == 0:
            assert_mirrored(buffer, rng)
    buffer.extend(rows(rng, 5))  # a block that wraps
    buffer.add(transition(rng))
    buffer.extend(rows(rng, 7))  # a whole capacity at once
    assert_mirrored(buffer, rng)
    other = ReplayBuffer(3, 2, capacity=7)
    other.on(CPU)  # a mirror made before the checkpoint is loaded
    other.load_state_dict(buffer.state_dict())
    assert_mirrored(other, rng)
    assert torch.equal(other.on(CPU).rows, buffer.on(CPU).rows)  # the buffer is full: every row is data


def test_a_mirror_of_a_loaded_buffer_far_below_its_capacity_copies_only_the_filled_rows():
    rng = np.random.default_rng(2)
    buffer = ReplayBuffer(3, 2, capacity=50_000)
    buffer.extend(rows(rng, 300))
    loaded = ReplayBuffer(3, 2, capacity=50_000)
    loaded.load_state_dict(buffer.state_dict())  # a resumed run: every row may have changed
    assert_mirrored(loaded, rng)
    assert len(loaded.on(CPU).rows) == buffers.MIRROR_ROWS


def test_the_mirror_follows_best_k_rebuilds_of_the_experience_buffer(mirror_rows):
    rng = np.random.default_rng(1)
    be = ExperienceBuffer(3, 2, ExperienceBufferConfig(be_policy="best_k", be_capacity=2, be_max_transitions=40))
    for episode_return, length in [(1.0, 6), (5.0, 4), (3.0, 9), (9.0, 3), (4.0, 5)]:
        be.offer(episode_return, rows(rng, length))
        assert_mirrored(be.storage, rng)
    assert len(be) == 4 + 3 and be.evictions == 2  # the returns 5 and 9 stay; 4 does not beat 5


@pytest.fixture
def device_replay(monkeypatch):
    monkeypatch.setattr(off_policy, "DEVICE_REPLAY", ("cpu", "cuda"))


@pytest.mark.parametrize("algo", ["asilfd", "sail", "opolo", "dac", "redq_lfd"])
def test_runs_drawing_on_the_device_are_reproducible_and_resume_exactly(tmp_path, demos_dir, device_replay, algo):
    params = {"hidden": [32, 32], "batch_size": 32, "start_steps": 100,
              **{"opolo": {"idm_pretrain_steps": 100}, "redq_lfd": {"pretrain_steps": 200}}.get(algo, {})}
    run = tiny_run(demos_dir, algo=algo, steps=350, eval_every=150, checkpoint_every=100)
    trainer = train(run, tmp_path / "split", params=params)
    assert trainer.algo.replay_on_device
    Trainer.resume(tmp_path / "split", steps=500, progress=False).train()
    train(replace(run, steps=500), tmp_path / "whole", params=params)
    rows_whole = metrics(tmp_path / "whole")
    assert len(rows_whole) >= 3 and metrics(tmp_path / "split") == rows_whole
    assert all(np.isfinite(float(r["eval/return_mean"])) for r in rows_whole)


def test_the_host_path_stays_the_default_on_cpu(tmp_path, demos_dir, monkeypatch):
    run = tiny_run(demos_dir, steps=300, eval_every=150)
    host = train(run, tmp_path / "host")
    assert not host.algo.replay_on_device
    monkeypatch.setattr(off_policy, "DEVICE_REPLAY", ("cpu",))
    train(run, tmp_path / "device")
    losses = [[r["losses/critic"] for r in metrics(tmp_path / d)] for d in ("host", "device")]
    assert losses[0] != losses[1], "the device path draws its indices from another generator"

"""Update precision (fp32 / bf16) and the --device option."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from algorithms import precision
from algorithms.asilfd import ASILfD
from algorithms.base import Batch
from algorithms.precision import cpu_flags, emulated_bf16_warning, resolve_precision, update_precision
from harness.cli import main
from harness.core.tasks import get_task
from harness.sweep.driver import SweepOptions, emulated_bf16_note, plan
from harness.sweep.grid import expand, load_sweep
from harness.trial.config import read_config_file
from harness.trial.registry import get_algo
from harness.trial.rundir_config import read_run_config
from harness.trial.trainer import Trainer
from tests.test_sweep import write_sweep
from tests.test_trainer import metrics, tiny_run, train

CPU = torch.device("cpu")


def one_batch(obs_dim: int, act_dim: int, size: int = 64) -> Batch:
    g = torch.Generator().manual_seed(0)
    return Batch(torch.randn(size, obs_dim, generator=g), torch.rand(size, act_dim, generator=g) * 2 - 1,
                 torch.randn(size, generator=g), torch.randn(size, obs_dim, generator=g),
                 (torch.rand(size, generator=g) < 0.1).float())


def losses_and_grads(precision: str) -> tuple[dict[str, float], list[torch.Tensor]]:
    task = get_task("Hopper-v5")
    cfg = get_algo("asilfd").make_config(task, {})
    algo = ASILfD(task.obs_dim, task.act_dim, 1.0, cfg, seed=0)
    batch = one_batch(task.obs_dim, task.act_dim)
    with update_precision(CPU, precision):
        y = algo.td_target(batch)
        q = algo.critics(batch.obs, batch.actions)
        critic_loss = ((q - y) ** 2).mean()
        actor_loss, _ = algo.actor_loss(batch)
    assert q.dtype == y.dtype == critic_loss.dtype == actor_loss.dtype == torch.float32
    critic_grads = torch.autograd.grad(critic_loss, list(algo.critics.parameters()))
    actor_grads = torch.autograd.grad(actor_loss, list(algo.actor.parameters()))
    assert all(g.dtype == torch.float32 for g in (*critic_grads, *actor_grads)), "fp32 master weights"
    return {"critic": critic_loss.item(), "actor": actor_loss.item()}, [*critic_grads, *actor_grads]


def test_bf16_update_matches_fp32_on_one_batch_to_bf16_accuracy():
    fp32_losses, fp32_grads = losses_and_grads("fp32")
    bf16_losses, bf16_grads = losses_and_grads("bf16")
    for key in fp32_losses:
        assert bf16_losses[key] == pytest.approx(fp32_losses[key], rel=3e-2), key
        assert bf16_losses[key] != fp32_losses[key], "bf16 must actually change the arithmetic"
    for a, b in zip(fp32_grads, bf16_grads):
        cosine = torch.nn.functional.cosine_similarity(a.flatten(), b.flatten(), dim=0)
        assert cosine > 0.98, cosine


def test_bf16_keeps_the_output_layers_in_float32_so_large_q_values_stay_resolved():
    """A Q-value near 300 has a bf16 spacing of 2: with a bf16 output layer, 2560 random (s, a)
    pairs collapse onto a handful of values. With the float32 output layer they stay distinct. (Here
    Q ≈ 300 comes from the output bias, the best case for the hidden layers' bf16 rounding; with Q
    built by the hidden activations the error is larger, about 0.2 on average, but not a grid.)"""
    task = get_task("Hopper-v5")
    algo = ASILfD(task.obs_dim, task.act_dim, 1.0, get_algo("asilfd").make_config(task, {}), seed=0)
    with torch.no_grad():
        algo.critics.layers[-1].bias += 300.0
    batch = one_batch(task.obs_dim, task.act_dim, size=256)
    q32 = algo.critics(batch.obs, batch.actions)
    with update_precision(CPU, "bf16"):
        q16 = algo.critics(batch.obs, batch.actions)
        actions = algo.actor(batch.obs)
    assert q16.dtype == actions.dtype == torch.float32
    assert (q16 - q32).abs().max() < 0.01
    assert q16.unique().numel() > 0.5 * q32.unique().numel() > 1000
    # What a bf16 output layer gives: its product in bf16, so with |Q| ≈ 300 built by the product
    # (zero bias) every value lands on bf16's grid (spacing 2 at 300); the float32 layer's do not.
    with torch.no_grad():
        algo.critics.layers[-1].bias.zero_()
        algo.critics.layers[-1].weight *= 300.0 / algo.critics(batch.obs, batch.actions).abs().mean()
    with update_precision(CPU, "bf16"):
        kept = algo.critics(batch.obs, batch.actions)
        algo.critics.layers[-1].output = False
        rounded = algo.critics(batch.obs, batch.actions)
    assert not torch.equal(kept, kept.bfloat16().float())
    assert torch.equal(rounded, rounded.bfloat16().float())


def test_an_optimizer_step_inside_the_bf16_context_reaches_the_next_forward():
    """Autocast's weight cache would keep serving the bf16 copy made before the step."""
    torch.manual_seed(0)
    layer, x = torch.nn.Linear(8, 8), torch.randn(4, 8)
    optimizer = torch.optim.SGD(layer.parameters(), lr=1.0)
    with update_precision(CPU, "bf16"):
        before = layer(x)
        before.sum().backward()
        optimizer.step()
        after = layer(x)
        assert not torch.equal(after, before)
    with update_precision(CPU, "bf16"):
        torch.testing.assert_close(layer(x), after, rtol=0, atol=0)  # what a fresh context computes


def test_bf16_behaviour_cloning_learns_as_fp32(demos_dir):
    """Pre-training runs thousands of steps in one context: with stale weights BC stalled at 0.22."""
    from algorithms.pretraining import behaviour_cloning
    from harness.demos import load_demos

    task = get_task("Hopper-v5")
    demos = load_demos("expert", task, demos_dir)
    obs, actions = torch.as_tensor(demos.obs), torch.as_tensor(demos.actions)
    losses = {}
    for p in ("fp32", "bf16"):
        torch.manual_seed(0)
        actor = get_algo("redq_bc").cls(task.obs_dim, task.act_dim, 1.0,
                                        get_algo("redq_bc").make_config(task, {}), seed=0).actor
        with update_precision(CPU, p):
            losses[p] = behaviour_cloning(actor, obs, actions, 400, 256, 1e-3, np.random.default_rng(0))["bc_loss"]
    assert losses["fp32"] < 0.2 and losses["bf16"] == pytest.approx(losses["fp32"], rel=0.15), losses


def test_fp32_context_changes_nothing():
    task = get_task("Hopper-v5")
    cfg = get_algo("asilfd").make_config(task, {})
    batch = one_batch(task.obs_dim, task.act_dim)
    plain = ASILfD(task.obs_dim, task.act_dim, 1.0, cfg, seed=0).critics(batch.obs, batch.actions)
    with update_precision(CPU, "fp32"):
        inside = ASILfD(task.obs_dim, task.act_dim, 1.0, cfg, seed=0).critics(batch.obs, batch.actions)
    assert torch.equal(plain, inside)


def test_bf16_runs_are_deterministic_and_resume_exactly(tmp_path, demos_dir):
    run = tiny_run(demos_dir, steps=500, precision="bf16")
    train(run, tmp_path / "split")
    resumed = Trainer.resume(tmp_path / "split", steps=800, progress=False)
    resumed.train()
    train(replace(run, steps=800), tmp_path / "whole")
    rows = metrics(tmp_path / "whole")
    assert len(rows) >= 3 and metrics(tmp_path / "split") == rows
    train(replace(run, steps=800, precision="fp32"), tmp_path / "fp32")
    fp32_losses = [r["losses/critic"] for r in metrics(tmp_path / "fp32")]
    assert fp32_losses != [r["losses/critic"] for r in rows], "bf16 and fp32 runs differ"
    assert np.isfinite([float(r["eval/return_mean"]) for r in rows]).all()


@pytest.mark.parametrize("device, message", [
    ("tpu", "device 'tpu' is not one of auto"),
    ("cuda:x", "device 'cuda:x' is not one of auto"),
])
def test_a_bad_device_is_a_one_line_error(tmp_path, capsys, device, message):
    code = main(["run", "--device", device, "--out", str(tmp_path / "r"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the CPU-only torch build's error")
def test_cuda_without_a_gpu_is_a_one_line_error_before_anything_is_written(tmp_path, capsys, demos_dir):
    code = main(["run", "--device", "cuda", "--demos-dir", str(demos_dir), "--out", str(tmp_path / "r"),
                 "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "sees no CUDA GPU; use --device cpu" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("flags, device, resolved", [
    ({"avx512f", "avx512_bf16"}, "cpu", "bf16"),  # Zen 4, Cooper Lake
    ({"avx512f", "amx_bf16", "amx_tile"}, "cpu", "bf16"),  # Sapphire Rapids
    ({"avx2", "avx512f"}, "cpu", "fp32"),  # bf16 only emulated: slower
    (set(), "cpu", "fp32"),  # no /proc/cpuinfo (macOS, Windows)
    ({"avx512_bf16"}, "cuda", "fp32"),  # no learning check on a GPU yet
])
def test_auto_precision_is_bf16_only_on_a_cpu_with_native_bf16(flags, device, resolved):
    assert resolve_precision("auto", device, flags) == resolved
    for explicit in ("fp32", "bf16"):
        assert resolve_precision(explicit, device, flags) == explicit
    with pytest.raises(ValueError, match="precision 'fp16' is not one of"):
        resolve_precision("fp16", device, flags)


@pytest.mark.parametrize("precision_, flags, device, warned", [
    ("bf16", {"avx2"}, "cpu", True),  # Zen 3: emulated, its step 18x slower than fp32's (BENCHMARKS.md)
    ("bf16", set(), "cpu", True),
    ("bf16", {"avx512_bf16"}, "cpu", False),
    ("bf16", {"amx_bf16"}, "cpu", False),
    ("bf16", {"avx2"}, "cuda", False),  # a GPU's bfloat16 is its own
    ("fp32", {"avx2"}, "cpu", False),
])
def test_bf16_on_a_cpu_that_emulates_it_is_warned_about(precision_, flags, device, warned):
    warning = emulated_bf16_warning(precision_, device, flags)
    assert (warning is not None) == warned
    if warned:
        assert "emulates" in warning and "--precision fp32" in warning


@pytest.mark.parametrize("flags, warned", [({"avx2"}, True), ({"avx512_bf16"}, False)])
def test_harness_run_warns_when_its_bf16_would_be_emulated(tmp_path, capsys, demos_dir, monkeypatch, flags, warned):
    monkeypatch.setattr(precision, "cpu_flags", lambda: flags)
    code = main(["run", "--precision", "bf16", "--demos-dir", str(demos_dir), "--steps", "20", "--eval-every", "20",
                 "--eval-episodes", "1", "--set", "start_steps=10", "--out", str(tmp_path / "r"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert ("warning: bf16 updates on a CPU without AVX512-BF16" in err) == warned, err


def test_a_sweeps_precision_can_be_overridden_and_a_started_trial_keeps_its_own(tmp_path, monkeypatch):
    monkeypatch.setattr(precision, "cpu_flags", lambda: {"avx2"})
    sweep = load_sweep(write_sweep(tmp_path / "tiny.yaml", precision="bf16"))
    state, trials = plan(sweep, tmp_path / "tiny", SweepOptions())
    assert {t.run.precision for t in trials} == {"bf16"} and state["precision_override"] is None
    assert emulated_bf16_note(trials).startswith(f"{len(trials)} of {len(trials)} trials run bf16 updates on a CPU")
    state, trials = plan(sweep, tmp_path / "tiny", SweepOptions(precision="fp32"))
    assert {t.run.precision for t in trials} == {"fp32"} and state["precision_override"] == "fp32"
    # a resume keeps the override for trials not yet started; one started earlier keeps its precision
    started = trials[0].to_dict()
    started["run"]["precision"] = "bf16"
    state["trials"] = [started]
    (tmp_path / "tiny").mkdir()
    (tmp_path / "tiny" / "sweep.json").write_text(json.dumps(state))
    _, resumed = plan(sweep, tmp_path / "tiny", SweepOptions(resume=True))
    assert [t.run.precision for t in resumed] == ["bf16"] + ["fp32"] * (len(trials) - 1)
    assert emulated_bf16_note(resumed).startswith(f"1 of {len(trials)} trials") and emulated_bf16_note(trials) is None


def test_cpu_flags_reads_the_flags_line(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: fpu avx512f avx512_bf16\n")
    assert cpu_flags(cpuinfo) == {"fpu", "avx512f", "avx512_bf16"}
    assert cpu_flags(tmp_path / "missing") == set()


@pytest.mark.parametrize("flags, resolved", [({"amx_bf16"}, "bf16"), (set(), "fp32")])
def test_a_run_and_a_sweep_record_what_auto_resolved_to(tmp_path, demos_dir, monkeypatch, flags, resolved):
    monkeypatch.setattr(precision, "cpu_flags", lambda: flags)
    trainer = Trainer.create(tiny_run(demos_dir, precision="auto"), {}, tmp_path / "r", progress=False)
    trainer.lock.release()
    assert trainer.run.precision == resolved
    assert read_run_config(tmp_path / "r")[0].precision == resolved
    sweep = load_sweep(write_sweep(tmp_path / "tiny.yaml"))
    assert sweep.precision == "auto"
    assert {t.run.precision for t in expand(sweep, "tiny")} == {resolved}


def test_a_resumed_run_keeps_its_precision_and_an_old_config_means_fp32(tmp_path, demos_dir, monkeypatch):
    monkeypatch.setattr(precision, "cpu_flags", lambda: {"avx512_bf16"})
    train(tiny_run(demos_dir, steps=200, eval_every=200, eval_episodes=1, precision="fp32"), tmp_path / "r")
    resumed = Trainer.resume(tmp_path / "r", steps=300, progress=False)
    resumed.lock.release()
    assert resumed.run.precision == "fp32" and read_run_config(tmp_path / "r")[0].precision == "fp32"
    config = tmp_path / "r" / "config.yaml"  # a run written before `auto` existed has no precision key
    config.write_text("\n".join(line for line in config.read_text().splitlines() if "precision:" not in line))
    assert read_run_config(tmp_path / "r")[0].precision == "fp32"
    assert read_config_file(config)[0]["precision"] == "fp32"  # `harness run --config` of it

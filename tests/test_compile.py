"""``--compile``: the critic loss through torch.compile (inductor) gives eager's numbers to float32
rounding, draws the same random numbers, and a compiled run resumes exactly."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from harness.cli import main
from harness.core.tasks import get_task
from harness.sweep.grid import expand, load_sweep
from harness.trial.registry import get_algo
from harness.trial.trainer import Trainer
from tests.test_precision import one_batch
from tests.test_sweep import write_sweep
from tests.test_trainer import metrics, tiny_run, train


def critic_loss_and_grads(algo_name: str, compiled: bool,
                          params: dict | None = None) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor]:
    task = get_task("Hopper-v5")
    entry = get_algo(algo_name)
    algo = entry.cls(task.obs_dim, task.act_dim, 1.0, entry.make_config(task, params or {}), seed=0)
    if compiled:
        algo.compile_update()
        assert is_compiled(algo.critic_loss)
    batch = one_batch(task.obs_dim, task.act_dim)
    if hasattr(algo, "relabel"):  # SAIL's batches carry the discriminator's reward, as its sample_batch makes them
        batch = algo.relabel(batch)
    for _ in range(2):  # the second call runs the compiled graph, not the tracing
        loss, _ = algo.critic_loss(batch)
    grads = torch.autograd.grad(loss, list(algo.critics.parameters()))
    return loss.detach(), list(grads), algo.torch_rng.get_state()


def is_compiled(method) -> bool:
    return hasattr(method, "_torchdynamo_orig_callable")  # what torch.compile's wrapper carries


# A critic subset; OPOLO adds a term; one hidden layer runs the critics' closed-form backward.
@pytest.mark.parametrize("algo, params", [("asilfd", None), ("redq", None), ("opolo", None), ("sail", None),
                                          ("asilfd", {"hidden": [256]})])
def test_compiled_critic_loss_equals_eager_on_one_batch_and_draws_the_same_noise(algo, params):
    eager_loss, eager_grads, eager_rng = critic_loss_and_grads(algo, compiled=False, params=params)
    loss, grads, rng = critic_loss_and_grads(algo, compiled=True, params=params)
    assert loss.item() == pytest.approx(eager_loss.item(), rel=1e-5)
    for a, b in zip(eager_grads, grads):
        torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-6)
    assert torch.equal(rng, eager_rng), "target noise and critic subsets come from the method's generator"


def test_a_compiled_run_resumes_exactly_and_stays_near_the_eager_run(tmp_path, demos_dir):
    run = tiny_run(demos_dir, steps=400, compile=True)
    assert is_compiled(train(run, tmp_path / "split").algo.critic_loss)
    resumed = Trainer.resume(tmp_path / "split", steps=600, progress=False)
    assert is_compiled(resumed.algo.critic_loss)
    resumed.train()
    train(replace(run, steps=600), tmp_path / "whole")
    rows = metrics(tmp_path / "whole")
    assert len(rows) >= 3 and metrics(tmp_path / "split") == rows
    assert "compile: true" in (tmp_path / "whole" / "config.yaml").read_text()
    train(replace(run, steps=600, compile=False), tmp_path / "eager")
    eager = metrics(tmp_path / "eager")
    first_update = next(i for i, r in enumerate(eager) if r["losses/critic"])
    assert float(rows[first_update]["losses/critic"]) == pytest.approx(float(eager[first_update]["losses/critic"]),
                                                                       rel=1e-4)


def test_compile_of_a_method_it_was_not_measured_on_is_a_one_line_error(tmp_path, capsys, demos_dir):
    code = main(["run", "--algo", "awac", "--compile", "--demos-dir", str(demos_dir),
                 "--out", str(tmp_path / "r"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "--compile: awac has no update part that torch.compile" in err, err
    assert len(err.splitlines()) == 1 and not (tmp_path / "r").exists()


def test_a_sweep_file_compiles_every_trial(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path / "tiny.yaml", compile=True))
    assert {t.run.compile for t in expand(sweep, "tiny")} == {True}
    assert {t.run.compile for t in expand(load_sweep(write_sweep(tmp_path / "plain.yaml")), "tiny")} == {False}

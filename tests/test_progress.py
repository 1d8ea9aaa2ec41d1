"""The sweep's progress view prints the final table once."""

from __future__ import annotations

from types import SimpleNamespace

from harness.sweep.progress import ProgressView


def fake_trial(trial_id: str) -> SimpleNamespace:
    return SimpleNamespace(config={"trial": {"trial_id": trial_id}})


def test_the_final_table_is_printed_once(capsys):
    view = ProgressView("sweep t", {"a": (100, 0), "b": (100, 0)}, refresh=3600)
    for tid in ("a", "b"):
        view.on_trial_start(0, [], fake_trial(tid))
        view.on_trial_result(0, [], fake_trial(tid), {"step": 50, "eval/return_mean": 1.0})
    view.on_trial_complete(0, [], fake_trial("a"))
    view.on_trial_complete(0, [], fake_trial("b"))
    view.on_experiment_end([])
    err = capsys.readouterr().err
    assert err.count("sweep t · 2/2 done") == 1, err
    assert err.count("sweep t ·") == 2  # after each trial's end, and no repeat at the experiment's end


def test_the_trainer_reports_progress_every_few_hundred_steps(tmp_path, demos_dir):
    from harness.trial.trainer import PROGRESS_EVERY, Trainer
    from tests.conftest import TINY_PARAMS
    from tests.test_trainer import tiny_run

    seen: list[int] = []
    trainer = Trainer.create(tiny_run(demos_dir, steps=1200), dict(TINY_PARAMS), tmp_path / "r",
                             progress=False, on_progress=seen.append)
    trainer.train()
    assert seen == list(range(PROGRESS_EVERY, 1201, PROGRESS_EVERY))


def test_the_step_column_moves_between_evaluations(capsys):
    view = ProgressView("sweep t", {"a": (10_000, 0)}, refresh=0)
    view.on_trial_start(0, [], fake_trial("a"))
    view.on_trial_result(0, [], fake_trial("a"), {"step": 500, "trial_id": "a"})  # a progress report
    view.print_table(force=True)
    assert "500/10000" in capsys.readouterr().err

"""`harness sweep --estimate`: probes, scheduling, and that nothing is launched or written."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from harness.cli import main
from harness.sweep.estimate import wall_time
from harness.trial.probe import Rates, trial_seconds
from tests.test_sweep import write_sweep


def test_wall_time_packs_longest_first_onto_the_slots():
    assert wall_time([3, 5, 3, 4, 3], 2) == 10  # longest first: 5 | 4, then 5 | 4+3, 5+3 | 7, 8 | 7+3
    assert wall_time([5, 4, 3, 3, 3], 1) == 18
    assert wall_time([2, 2], 8) == 2


def test_estimate_probes_each_configuration_and_launches_nothing(tmp_path, capsys, monkeypatch, demos_dir):
    monkeypatch.chdir(tmp_path)
    sweep_file = write_sweep(tmp_path / "est.yaml", name="est", seeds=[1, 2, 3], algorithms=["asilfd", "redq"],
                             variants=None)
    assert main(["sweep", str(sweep_file), "--estimate", "--machines", "1,3"]) == 0
    out = capsys.readouterr().out
    assert "probing 2 configurations" in out
    assert "| asilfd | Hopper-v5 | default | 3 |" in out and "| redq | Hopper-v5 | default | 3 |" in out
    assert "6 trials" in out
    assert "on 1 machine like this one:" in out and "on 3 machines like this one:" in out
    assert not (tmp_path / "results").exists(), "an estimate writes nothing"


@pytest.mark.parametrize("machines", ["0", "x", ""])
def test_estimate_refuses_bad_machine_counts(tmp_path, capsys, machines):
    sweep_file = write_sweep(tmp_path / "est.yaml", name="est")
    assert main(["sweep", str(sweep_file), "--estimate", "--machines", machines]) == 2
    assert "--machines" in capsys.readouterr().err


def test_only_takes_a_plus_separator_a_quoted_bar_and_repeated_keys():
    from harness.sweep.grid import parse_only

    expected = {"algo": {"asilfd", "redq"}, "task": {"Hopper-v5"}}
    assert parse_only(["task=Hopper-v5,algo=asilfd+redq"]) == expected
    assert parse_only(["task=Hopper-v5,algo=asilfd|redq"]) == expected
    assert parse_only(["task=Hopper-v5", "algo=asilfd", "algo=redq"]) == expected


def test_a_trials_memory_reservation_covers_its_full_buffer_twice():
    from algorithms.buffers import transition_bytes
    from harness.sweep.grid import expand, load_sweep
    from harness.sweep.worker import BASE_MEMORY, trial_memory

    sweep = load_sweep("paper_table1")
    by_task = {t.task: trial_memory(t) for t in expand(sweep, "paper")}
    assert by_task["Ant-v5"] == BASE_MEMORY + 2 * 1_000_000 * transition_bytes(27, 8)
    assert by_task["Hopper-v5"] < by_task["Ant-v5"]
    # BENCHMARKS.md measured 0.86 GiB peak for Ant with a full buffer: the reservation covers it
    assert by_task["Ant-v5"] > 0.86 * 2**30


def test_a_trials_time_counts_every_evaluation_it_runs():
    rates = Rates(env_steps=100.0, pretrain_steps=1000.0, eval_steps=10_000.0)
    online, offline = SimpleNamespace(), SimpleNamespace(pretrain_steps=5000)
    evaluation = 10 * 1000 / 10_000  # 10 full-length episodes
    # 10 grid evaluations + the final one; with an offline phase also the pre-trained policy's.
    assert trial_seconds(rates, online, 1000, 100, 10) == pytest.approx(10 + 11 * evaluation)
    assert trial_seconds(rates, offline, 1000, 100, 10) == pytest.approx(10 + 5 + 12 * evaluation)

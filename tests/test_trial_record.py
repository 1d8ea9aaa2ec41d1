"""benchmarks/trial_record.py reads a trial's wall-time split from its own metrics.csv."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "trial_record.py"


def load_script():
    spec = importlib.util.spec_from_file_location("trial_record", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_metrics(run: Path, seconds_per_step: list[tuple[int, float]], eval_time: float) -> None:
    """Rows every 2000 steps, each stretch (up to its step) at its own pace in seconds per step."""
    run.mkdir()
    wall, step, rows = 0.0, 0, []
    for until, pace in seconds_per_step:
        while step < until:
            step += 2000
            wall += 2000 * pace
            rows.append({"step": step, "eval/return_mean": 1000.0, "charts/wall_time": wall,
                         "charts/eval_time": eval_time, "charts/checkpoint_time": 0.0})
    with (run / "metrics.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def test_rates_per_chunk_and_evaluation_share_come_from_the_record(tmp_path, capsys):
    run = tmp_path / "asilfd_Hopper-v5_expert_s10"
    # 0-10k at 100 steps/s, 10-20k at 50 steps/s: 100 s + 200 s of wall time
    write_metrics(run, [(10_000, 0.01), (20_000, 0.02)], eval_time=3.0)
    trial_record = load_script()
    assert trial_record.chunk_rates(trial_record.read_record(run), 10_000) == pytest.approx([100, 50])

    assert trial_record.main([str(run), "--chunk", "10000"]) == 0
    row = capsys.readouterr().out.splitlines()[-1].split(" | ")
    assert row[1:4] == ["not recorded", "20000", "300 s"]
    assert row[4:7] == ["66.7", "100.0", "50.0"]
    assert row[7] == "30.0 s (10.0%)"  # 10 evaluations of 3 s in 300 s


def test_a_directory_without_a_record_is_named(tmp_path, capsys):
    trial_record = load_script()
    with pytest.raises(SystemExit) as exit_:
        trial_record.main([str(tmp_path)])
    assert exit_.value.code == 2
    assert "no metrics.csv" in capsys.readouterr().err


def test_a_malformed_record_names_its_file_and_line(tmp_path, capsys):
    run = tmp_path / "run"
    write_metrics(run, [(4000, 0.01)], eval_time=1.0)
    text = (run / "metrics.csv").read_text().replace("\n4000,", "\nfour thousand,")
    (run / "metrics.csv").write_text(text)
    trial_record = load_script()
    with pytest.raises(SystemExit) as exit_:
        trial_record.main([str(run)])
    assert exit_.value.code == 2
    assert "metrics.csv: line 3 has no valid step" in capsys.readouterr().err

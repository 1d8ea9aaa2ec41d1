"""reports.evidence: the statistics behind RESULTS.md, on fixed data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.stats import mannwhitneyu

from reports import evidence


def write_run(root: Path, name: str, seed: int, returns: list[float], precision: str = "fp32",
              task: str = "Hopper-v5", finished: bool = True, algo: str = "asilfd") -> None:
    run_dir = root / name
    run_dir.mkdir(parents=True)
    config = {"run": {"algo": algo, "task": task, "demos": "expert", "seed": seed, "steps": 30000,
                      "precision": precision}, "params": {"hidden": [256, 256]}}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    steps = [2000 * (i + 1) + 37 for i in range(len(returns))]
    pd.DataFrame({"step": steps, "eval/return_mean": returns}).to_csv(run_dir / "metrics.csv", index=False)
    status = {"status": "finished" if finished else "running", "step": steps[-1]}
    (run_dir / "status.json").write_text(json.dumps(status))


def test_window_means_average_each_runs_points_inside_the_window():
    frame = pd.DataFrame({"run": ["a"] * 4 + ["b"] * 2, "step": [9000, 10000, 15000, 20001, 12000, 19000],
                          "return": [1.0, 2.0, 4.0, 100.0, 10.0, 20.0]})
    assert evidence.window_means(frame, 10_000, 20_000).to_dict() == {"a": 3.0, "b": 15.0}


def test_compare_gives_means_mann_whitney_and_probability_of_improvement():
    a, b = np.array([5.0, 6.0, 7.0, 8.0]), np.array([1.0, 2.0, 6.0])
    c = evidence.compare(a, b)
    assert c["mean_a"] == 6.5 and c["mean_b"] == 3.0 and c["diff"] == 3.5
    assert c["diff_lo"] < 3.5 < c["diff_hi"]
    assert c["p_mannwhitney"] == pytest.approx(mannwhitneyu(a, b).pvalue)
    # 12 pairs: a wins 10, ties 1 (6 vs 6), loses 1 (5 vs 6) → (10 + 0.5) / 12
    assert c["p_improve"] == pytest.approx(10.5 / 12)


def test_curve_bins_evaluations_onto_the_grid_and_averages_across_runs():
    frame = pd.DataFrame({"run": ["a", "a", "b"], "step": [2037, 3999, 2500], "return": [10.0, 30.0, 40.0]})
    c = evidence.curve(frame)
    assert c["x"].tolist() == [2000] and c["runs"].tolist() == [2]
    assert c["mean"].iloc[0] == 30.0  # a: mean(10, 30) = 20; b: 40
    assert c["lo"].iloc[0] == 20.0 and c["hi"].iloc[0] == 40.0


def test_render_reads_only_finished_runs_and_reports_both_comparisons(tmp_path):
    shared = Path(evidence.__file__).resolve().parents[1] / "evidence" / evidence.REFERENCE_FILE
    (tmp_path / "reference").mkdir()
    (tmp_path / evidence.REFERENCE_FILE).write_bytes(shared.read_bytes())
    for seed, level in ((10, 300.0), (20, 400.0), (30, 500.0)):
        for precision in ("fp32", "bf16"):
            write_run(tmp_path / "check", f"h_{precision}_{seed}", seed, [level] * 15, precision)
    write_run(tmp_path / "check", "unfinished", 40, [9999.0] * 15, finished=False)
    text = evidence.render(tmp_path)
    assert "ours 300 / 400 / 500 (mean 400)" in text
    assert "9999" not in text, "an unfinished run is left out"
    # the authors' runs over 10k–20k, as the reference README states them
    assert "authors 880 / 586 / 427 / 249 / 585 (mean 546)" in text
    assert "authors 1195 / 754 / 789 / 370 / 787 (mean 779)" in text
    assert "### Walker2d-v5\n\nNot run yet." in text
    assert "no finished run in `evidence/baselines/`" in text


def test_every_method_block_names_a_variant_by_its_run_directory_and_puts_asilfd_first(tmp_path):
    (tmp_path / "reference").mkdir()
    shared = Path(evidence.__file__).resolve().parents[1] / "evidence" / evidence.REFERENCE_FILE
    (tmp_path / evidence.REFERENCE_FILE).write_bytes(shared.read_bytes())
    for seed in (10, 20):
        write_run(tmp_path / "check", f"asilfd_Hopper-v5_expert_fp32_s{seed}", seed, [700.0] * 15)
        write_run(tmp_path / "baselines", f"dac_Hopper-v5_expert_s{seed}", seed, [35.0] * 15, algo="dac")
        write_run(tmp_path / "baselines", f"dac_abs_terminal_Hopper-v5_expert_s{seed}", seed, [350.0] * 15,
                  algo="dac")
    block = evidence.render(tmp_path).split("## Every method")[1]
    rows = [line for line in block.splitlines() if line.startswith("| ") and "seeds" not in line
            and "step" not in line]
    assert [row.split(" | ")[0] for row in rows[:3]] == ["| asilfd", "| dac", "| dac_abs_terminal"]
    assert "| dac_abs_terminal | 10, 20 | 350 / 350 | 350 / 350 | 0.100 [0.100, 0.100] |" in block

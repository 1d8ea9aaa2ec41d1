"""``harness report RUN_DIR...``: single runs get the sweep's report, plus their configuration."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from harness.cli import main
from harness.core.errors import HarnessError
from harness.core.rundir import write_status
from reports.runs import config_table, load_runs
from tests.conftest import TINY_PARAMS
from tests.test_reports import pdf_pages
from tests.test_trainer import tiny_run, train

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def runs(tmp_path_factory, demos_dir) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for name, seed, ratio in (("s3", 3, 0.25), ("s4", 4, 0.25), ("s3_half", 3, 0.5)):
        train(tiny_run(demos_dir, steps=400, seed=seed), root / name, params={**TINY_PARAMS, "ratio": ratio})
        out[name] = root / name
    return out


def report(*argv: str) -> subprocess.CompletedProcess:
    code = ("import sys; from harness.cli import main; rc = main(sys.argv[1:]); "
            "print('TORCH', 'torch' in sys.modules); sys.exit(rc)")
    return subprocess.run([sys.executable, "-c", code, "report", *argv, "--reps", "100"], capture_output=True,
                          text=True, cwd=REPO, timeout=300)


def test_one_run_gets_curves_config_and_metadata_without_torch(runs):
    done = report(str(runs["s3"]))
    assert done.returncode == 0, done.stderr
    assert "TORCH False" in done.stdout
    pdf = runs["s3"] / "report.pdf"
    assert "metadata, configuration, figure 4, table 1, statistics, sample efficiency" in done.stdout
    assert pdf_pages(pdf) == 6
    folder = runs["s3"] / "report"
    with open(folder / "config.csv", newline="") as f:
        rows = {r["key"]: r["value"] for r in csv.DictReader(f)}
    config = yaml.safe_load((runs["s3"] / "config.yaml").read_text())
    assert len(rows) == len(config["run"]) + len(config["params"])
    assert rows["run.seed"] == "3" and rows["params.ratio"] == "0.25" and rows["params.hidden"] == "[32, 32]"
    with open(folder / "statistics_scores.csv", newline="") as f:
        [score] = list(csv.DictReader(f))
    with open(runs["s3"] / "metrics.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    assert float(score["final"]) == pytest.approx(float(last["eval/return_mean"]) / 3500.0)


def test_runs_of_one_config_are_seeds_and_a_differing_param_is_a_variant(runs):
    results = load_runs([runs["s3"], runs["s4"], runs["s3_half"]])
    methods = results.trials.set_index("trial_id")["method"].to_dict()
    assert methods == {"s3": "asilfd [ratio=0.25]", "s4": "asilfd [ratio=0.25]", "s3_half": "asilfd [ratio=0.5]"}
    assert results.source == "runs" and results.name == "3 runs"
    assert set(config_table(results)["trial_id"]) == {"s3", "s4", "s3_half"}
    out = runs["s3"].parent / "several.pdf"
    done = report(str(runs["s3"]), str(runs["s4"]), str(runs["s3_half"]), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "figure 6" in done.stdout  # the ratio ablation page, as in a sweep
    assert (out.with_suffix("") / "figure4_learning_curves.png").is_file()


def test_an_unfinished_run_is_reported_and_marked(runs, tmp_path):
    copy = tmp_path / "unfinished"
    copy.mkdir()
    for f in runs["s4"].iterdir():
        if f.is_file():
            (copy / f.name).write_bytes(f.read_bytes())
    write_status(copy, "running", 250)
    results = load_runs([copy])
    assert results.trials["status"].tolist() == ["unfinished"]


def test_bad_paths_get_one_line_errors(runs, tmp_path, capsys):
    with pytest.raises(HarnessError, match="neither a sweep nor a run directory"):
        load_runs([runs["s3"], tmp_path])
    assert main(["report", str(runs["s3"]), str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a run directory" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "config.yaml").write_bytes((runs["s3"] / "config.yaml").read_bytes())
    with pytest.raises(HarnessError, match="no evaluations to report: .*metrics.csv has no rows yet"):
        load_runs([empty])

"""reports.evidence: the statistics behind RESULTS.md, on fixed data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.stats
import yaml
from scipy.stats import mannwhitneyu

from harness.core.errors import HarnessError
from reports import evidence
from reports.load import load_sweep
from reports.pdf import REPORT_PDF, build_report
from reports.studies import authors, find, tables
from reports.studies.data import Evidence
from reports.studies.study import STUDY_FILE

EVIDENCE = Path(evidence.__file__).resolve().parents[1] / "evidence"
REFERENCE, AUTHORS_RUNS = "reference", "authors_runs"
"""the committed folders of runs of the authors' code"""


def write_run(root: Path, name: str, seed: int, returns: list[float], precision: str = "fp32",
              task: str = "Hopper-v5", finished: bool = True, algo: str = "asilfd",
              **columns: list[float]) -> None:
    run_dir = root / name
    run_dir.mkdir(parents=True)
    config = {"run": {"algo": algo, "task": task, "demos": "expert", "seed": seed, "steps": 30000,
                      "precision": precision}, "params": {"hidden": [256, 256]}}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    steps = [2000 * (i + 1) + 37 for i in range(len(returns))]
    metrics = {"step": steps, "eval/return_mean": returns, **{k.replace("__", "/"): v for k, v in columns.items()}}
    pd.DataFrame(metrics).to_csv(run_dir / "metrics.csv", index=False)
    status = {"status": "finished" if finished else "running", "step": steps[-1]}
    (run_dir / "status.json").write_text(json.dumps(status))


COMMITTED_REFERENCE = EVIDENCE / REFERENCE
FIRST_REFERENCE = "authors_code_hopper_v5_expert.csv"
"""the first five reference runs (s10a hand-noted; the window means of its README)"""


def copy_reference(root: Path, names: tuple[str, ...] = (FIRST_REFERENCE,)) -> None:
    """Committed reference runs of the authors' code, into a fabricated evidence folder."""
    (root / REFERENCE).mkdir(exist_ok=True)
    for name in names:
        (root / REFERENCE / name).write_bytes((COMMITTED_REFERENCE / name).read_bytes())


@pytest.fixture(autouse=True)
def studies(tmp_path):
    """The committed study declarations, so that a fabricated evidence folder renders as the committed one."""
    for declaration in EVIDENCE.rglob(STUDY_FILE):
        target = tmp_path / declaration.relative_to(EVIDENCE)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(declaration.read_bytes())


def load_reference(root: Path) -> pd.DataFrame:
    """The runs of the authors' code that the authors-code study of ``root`` reads."""
    (study,) = [s for s in find(root) if s.kind == "authors_code"]
    return authors.theirs(study, Evidence(root))


def test_window_means_average_each_runs_points_inside_the_window():
    frame = pd.DataFrame({"run": ["a"] * 4 + ["b"] * 2, "step": [9000, 10000, 15000, 20001, 12000, 19000],
                          "return": [1.0, 2.0, 4.0, 100.0, 10.0, 20.0]})
    assert tables.window_means(frame, 10_000, 20_000).to_dict() == {"a": 3.0, "b": 15.0}


def test_compare_gives_means_mann_whitney_and_probability_of_improvement():
    a, b = np.array([5.0, 6.0, 7.0, 8.0]), np.array([1.0, 2.0, 6.0])
    c = tables.compare(a, b)
    assert c["mean_a"] == 6.5 and c["mean_b"] == 3.0 and c["diff"] == 3.5
    assert c["diff_lo"] < 3.5 < c["diff_hi"]
    assert c["p_mannwhitney"] == pytest.approx(mannwhitneyu(a, b).pvalue)
    # 12 pairs: a wins 10, ties 1 (6 vs 6), loses 1 (5 vs 6) → (10 + 0.5) / 12
    assert c["p_improve"] == pytest.approx(10.5 / 12)


def test_curve_bins_evaluations_onto_the_grid_and_averages_across_runs():
    frame = pd.DataFrame({"run": ["a", "a", "b"], "step": [2037, 3999, 2500], "return": [10.0, 30.0, 40.0]})
    c = tables.curve(frame)
    assert c["x"].tolist() == [2000] and c["runs"].tolist() == [2]
    assert c["mean"].iloc[0] == 30.0  # a: mean(10, 30) = 20; b: 40
    # A 95% t-interval over the two runs (1 degree of freedom), not the bootstrap's [20, 40]
    half = scipy.stats.t.ppf(0.975, 1) * np.std([20.0, 40.0], ddof=1) / np.sqrt(2)
    assert c["lo"].iloc[0] == pytest.approx(30 - half) and c["hi"].iloc[0] == pytest.approx(30 + half)


def test_render_reads_only_finished_runs_and_reports_both_comparisons(tmp_path):
    copy_reference(tmp_path)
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
    copy_reference(tmp_path)
    for seed in (10, 20):
        write_run(tmp_path / "check", f"asilfd_Hopper-v5_expert_fp32_s{seed}", seed, [700.0] * 15)
        write_run(tmp_path / "baselines", f"dac_Hopper-v5_expert_s{seed}", seed, [35.0] * 15, algo="dac")
        write_run(tmp_path / "baselines", f"dac_abs_terminal_Hopper-v5_expert_s{seed}", seed, [350.0] * 15,
                  algo="dac")
    block = evidence.render(tmp_path).split("## Every method")[1]
    rows = [line for line in block.splitlines() if line.startswith("| ") and "seeds" not in line
            and "step" not in line]
    assert [row.split(" | ")[0] for row in rows[:3]] == ["| asilfd", "| dac", "| dac_abs_terminal"]
    assert ("| dac_abs_terminal | 10, 20 | – / – | 350 / 350 | 350 / 350 | 0.100 [0.100, 0.100] (0.100 / 0.100) |"
            in block)


def write_trial(sweep: Path, algo: str, seed: int, level: float, task: str = "Hopper-v5", steps: int = 100_000,
                finished: bool = True, hidden: tuple[int, ...] = (256, 256), pretrained: float | None = None,
                q_mean: float | None = None, precision: str = "bf16", name: str | None = None,
                offset: int = 13) -> None:
    """A sweep trial directory whose evaluations sit at ``level`` from 2k to ``steps``, each logged
    ``offset`` steps after its grid step (0: at it, as on a task whose episodes never end early)."""
    trial = sweep / "trials" / (name or f"{algo}-{task}-expert-s{seed}")
    trial.mkdir(parents=True)
    run = {"algo": algo, "task": task, "demos": "expert", "seed": seed, "steps": steps, "eval_every": 2000,
           "precision": precision}
    (trial / "config.yaml").write_text(yaml.safe_dump({"run": run, "params": {"hidden": list(hidden)}}))
    grid = list(range(2000, steps + 1, 2000))
    metrics = {"step": [x + offset for x in grid], "eval/return_mean": [level] * len(grid)}
    if pretrained is not None:  # a method with an offline phase logs its policy's return in every row
        metrics["pretrain/eval_return"] = [pretrained] * len(grid)
    if q_mean is not None:  # the critics' mean Q, rising to q_mean at the last evaluation
        metrics["losses/q_mean"] = list(np.linspace(0.0, q_mean, len(grid)))
    pd.DataFrame(metrics).to_csv(trial / "metrics.csv", index=False)
    (trial / "status.json").write_text(json.dumps({"status": "finished" if finished else "running",
                                                   "step": grid[-1] + offset}))


@pytest.mark.parametrize("seeds", [(10,), (10, 20)])
def test_an_ordering_of_fewer_than_three_runs_a_side_is_not_called(tmp_path, seeds):
    """Separated runs make the bootstrap interval [1, 1]; the rank test still cannot call it."""
    copy_reference(tmp_path)
    for algo, level in {"asilfd": 3600.0, "redq_lfd": 700.0}.items():
        for k, seed in enumerate(seeds):
            write_trial(tmp_path / "fidelity", algo, seed, level + 10 * k)
    block = evidence.render(tmp_path).split("## Fidelity sweep")[1]
    row = next(line for line in block.splitlines() if line.startswith("| asilfd > redq_lfd |"))
    assert f"| {len(seeds)} / {len(seeds)} |" in row and "| 1.00 [1.00, 1.00] |" in row
    assert row.endswith("| not resolved |"), row


def test_fidelity_block_reports_checkpoints_thresholds_and_the_papers_orderings(tmp_path):
    copy_reference(tmp_path)
    levels = {"asilfd": 3600.0, "redq_lfd": 2100.0, "redq_bc": 2100.0, "redq": 700.0}
    for algo, level in levels.items():
        for k, seed in enumerate((10, 20, 30)):
            write_trial(tmp_path / "fidelity", algo, seed, level + 10 * k,
                        pretrained=1000.0 + seed if algo == "redq_bc" else None,
                        q_mean=5000.0 * seed if algo == "redq_lfd" else None,
                        precision="fp32" if (algo, seed) == ("redq_bc", 30) else "bf16")
    write_trial(tmp_path / "fidelity", "redq", 40, 99_999.0, finished=False)  # left out
    for seed in (10, 20):
        write_trial(tmp_path / "fidelity_paper_text", "asilfd", seed, 350.0, steps=60_000, hidden=(256,))
    text = evidence.render(tmp_path)
    block = text.split("## Fidelity sweep")[1]
    assert "99999" not in block and "### Walker2d-v5\n\nNo finished trial yet." in block
    assert ("Updates in bf16 in 11 of the 12 finished trials, fp32 in `redq_bc-Hopper-v5-expert-s30` (why: "
            "`evidence/README.md`).") in block
    # 3600, 3610, 3620 ÷ 3500 at 50k and 100k: mean 1.031, 95% t-interval ± t(0.975, 2) · (10 / √3) / 3500 = ± 0.007
    cell = "1.031 [1.024, 1.039] (1.029 / 1.031 / 1.034)"
    assert f"| asilfd | 3 (10, 20, 30) | – / – / – | – / – / – | {cell} | {cell} |" in block
    assert "| redq_bc | 3 (10, 20, 30) | 1010 / 1020 / 1030 | – / – / – |" in block  # the policy BC produced
    assert "| redq_lfd | 3 (10, 20, 30) | – / – / – | 50000 / 100000 / 150000 |" in block  # largest Q, per seed
    assert "is worth about 350 discounted (γ = 0.99)" in block  # 3500 over 1000 steps, discounted at 0.99
    assert "| redq | 3 (10, 20, 30) |" in block and block.count("| No (No / No / No) |") >= 3  # never 1000
    assert "| asilfd > redq_lfd | 3 / 3 |" in block and "1.00 [1.00, 1.00] | 0.05 | 0.05 | holds |" in block
    assert "| redq_lfd > redq_bc | 3 / 3 | 0.603 | 0.603 | 0.50 [" in block  # equal levels: no verdict
    assert "not resolved" in block and "| redq_bc > redq | 3 / 3 |" in block
    assert "| asilfd > redq | 3 / 3 |" in block  # the chain's two ends
    assert "| step | asilfd | redq_lfd | redq_bc | redq |" in block  # the paper's order, best first
    assert "| 100k | 1.03 [1.02, 1.04] |" in block  # the same t-interval as the 100k column, to 2 digits
    summary = text.split("## What reproduces and what does not, so far")[1].split("\n## ")[0]
    assert ("**Table 1 on Hopper-v5, 100k steps** (fidelity sweep; surpassing the basic reward 3500; ours: the "
            "seed mean, then each seed's own curve, No = never): asilfd (3 runs): paper at 180k, ours from 2.0k "
            "(per seed 2.0k / 2.0k / 2.0k); redq_lfd (3 runs): paper at 240k, ours never (per seed No / No / No) "
            "(the paper's step is beyond the budget);") in summary
    assert "8 orderings are tested here, each at p ≤ 0.05 without a correction" in block
    assert ("redq (3 runs): paper never, ours never (per seed No / No / No). The paper's orderings, on each run's "
            "average normalised return over its evaluations, not on Table 1's steps (8 orderings tested in the "
            "section, each at p ≤ 0.05 without a correction for testing several): asilfd > redq_lfd: holds (p 0.05, "
            "lowest possible 0.05);") in summary
    # every 20k window of the paper text's budget, none fixed before the runs; 2 runs against 3: no verdict
    assert "no window was fixed before these runs" in summary
    assert "0k–20k 350 (2 runs) against 3610 (3 runs), p 1.00, lowest possible 0.10: not resolved; 20k–40k" in summary
    paper = text.split("## The paper-text configuration")[1]
    assert "| 0k–20k | 3600 / 3610 / 3620 (3610) | 350 / 350 (350) |" in paper
    assert "| 40k–60k |" in paper and "| 60k–" not in paper


def test_each_trials_code_version_and_cpu_are_reported_where_recorded(tmp_path):
    from harness.core.provenance import record_segment
    from reports.pdf import metadata

    copy_reference(tmp_path)
    for seed in (10, 20, 30):
        write_trial(tmp_path / "fidelity", "asilfd", seed, 3600.0)
    trials = tmp_path / "fidelity" / "trials"
    record_segment(trials / "asilfd-Hopper-v5-expert-s10", 0, "fp32", 1, "cpu")
    record_segment(trials / "asilfd-Hopper-v5-expert-s10", 50_000, "fp32", 1, "cpu")  # resumed: same code
    results = load_sweep(tmp_path / "fidelity")
    row = results.trials.set_index("trial_id").loc["asilfd-Hopper-v5-expert-s10"]
    segment = json.loads((trials / "asilfd-Hopper-v5-expert-s10" / "provenance.json").read_text())["segments"][0]
    commit = (segment["commit"][:7] + ("+dirty" if segment["dirty"] else "") if segment["commit"]
              else f"version {segment['version']}")  # an installed package names its version
    cpu = segment["cpu"] + (f" ({segment['cpu_id']})" if segment["cpu_id"] else "")
    flags, torch = " ".join(segment["cpu_flags"]) or "none", segment["torch"]
    assert (row["commit"], row["cpu"], row["cpu_flags"], row["torch"]) == (commit, cpu, flags, torch)
    text = evidence.render(tmp_path)
    assert ("What the 3 finished trials trained on (`provenance.json`; a trial resumed on other code or another "
            "CPU lists each, joined by +): 2 trained before runs recorded it") in text
    assert f"| `asilfd-Hopper-v5-expert-s10` | `{commit}` | {cpu} | {flags} | {torch} | bf16 |" in text
    assert (f"{commit} on {cpu} (flags {flags}; torch {torch}): 1; not recorded"
            in dict(metadata(results))["trials' code, CPU and torch"])


def test_a_fidelity_trial_rerun_in_another_precision_sits_under_its_trial(tmp_path):
    copy_reference(tmp_path)
    walker = {"task": "Walker2d-v5", "pretrained": -15.0}
    for seed in (10, 20, 30):
        write_trial(tmp_path / "fidelity", "redq_lfd", seed, 340.0, q_mean=10_000.0, **walker)
    write_trial(tmp_path / "fidelity_precision", "redq_lfd", 20, 1700.0, q_mean=2000.0, precision="fp32",
                name="redq_lfd-Walker2d-v5-expert-s20-fp32", **walker)
    write_trial(tmp_path / "fidelity_precision", "redq_lfd", 30, 9.0, finished=False, precision="fp32",
                name="redq_lfd-Walker2d-v5-expert-s30-fp32", **walker)  # unfinished: left out
    block = evidence.render(tmp_path).split("### Fidelity trials rerun in another precision")[1].split("\n## ")[0]
    rows = [line for line in block.splitlines() if line.startswith("| `")]
    # 340 / 3400 = 0.100, 1700 / 3400 = 0.500, at the end and on average
    assert rows == ["| `redq_lfd-Walker2d-v5-expert-s20` | bf16 | -15 | 10000 | 0.100 | 0.100 |",
                    "| `redq_lfd-Walker2d-v5-expert-s20-fp32` | fp32 | -15 | 2000 | 0.500 | 0.500 |"]
    assert "(`" + (tmp_path / "fidelity_precision").as_posix() + "/`)" in block
    write_trial(tmp_path / "fidelity_precision", "redq_lfd", 10, 9.0, precision="fp32", **walker)  # the trial's name
    with pytest.raises(ValueError, match="rerun 'redq_lfd-Walker2d-v5-expert-s10' has its trial's name"):
        evidence.render(tmp_path)


@pytest.mark.parametrize("folder, heading", [("fidelity", "## Fidelity sweep"),
                                             ("table1_paper_text", "## Table 1's A-SILfD column")])
def test_the_committed_report_is_linked_and_called_out_of_date_when_a_trial_finished_after_it(tmp_path, folder,
                                                                                              heading):
    copy_reference(tmp_path)
    sweep = tmp_path / folder
    for seed in (10, 20):
        write_trial(sweep, "asilfd", seed, 900.0, steps=20_000)
    text = evidence.render(tmp_path).split(heading)[1].split("\n## ")[0]
    assert f"`harness report {sweep.as_posix()}` draws its figures (none committed yet)." in text
    build_report(load_sweep(sweep), sweep / REPORT_PDF, reps=20)  # where `harness report evidence/<folder>` puts it
    text = evidence.render(tmp_path).split(heading)[1]
    report = (sweep / "report").as_posix()
    assert f"`{report}.pdf` and its figures and tables in `{report}/`, drawn by `harness report " in text
    assert "from all 2 finished trials." in text
    link = text.split("](")[1].split(")")[0]
    assert link == f"{report}/figure4_learning_curves.png" and Path(link).is_file()
    write_trial(sweep, "asilfd", 30, 900.0, steps=20_000)
    write_trial(sweep, "redq", 10, 900.0, steps=20_000, finished=False)  # running: not owed a redraw
    text = evidence.render(tmp_path).split(heading)[1]
    assert "**out of date**: drawn from 2 of the 3 finished trials; `harness report " in text


def test_runs_of_the_authors_code_made_here_join_the_reference(tmp_path):
    copy_reference(tmp_path)
    (tmp_path / AUTHORS_RUNS).mkdir(exist_ok=True)
    rows = "".join(f"s40a,40,{step},{ret}\n" for step, ret in ((0, 20.0), (12000, 100.0), (18000, 300.0)))
    (tmp_path / AUTHORS_RUNS / "s40a.csv").write_text("run,seed,step,eval_return\n" + rows)
    reference = load_reference(tmp_path)
    assert reference["run"].nunique() == 6 and set(reference.loc[reference["run"] == "s40a", "origin"]) == {
        f"{AUTHORS_RUNS}/s40a.csv"}
    write_run(tmp_path / "check", "h_fp32_10", 10, [300.0] * 15)
    text = evidence.render(tmp_path)
    assert "and 1 made with `evidence/authors_runs/run.py` (s40a: `evidence/authors_runs/`" in text
    assert "authors 880 / 586 / 427 / 249 / 585 / 200 (mean 488)" in text  # s40a: mean(100, 300)
    (tmp_path / AUTHORS_RUNS / "again.csv").write_text("run,seed,step,eval_return\n" + rows)
    with pytest.raises(ValueError, match="name the same run"):
        load_reference(tmp_path)


def test_every_reference_file_is_pooled_and_the_hand_noted_run_is_also_left_out(tmp_path):
    names = tuple(sorted(p.name for p in COMMITTED_REFERENCE.glob("*.csv")))
    assert len(names) >= 2
    copy_reference(tmp_path, names)
    reference = load_reference(tmp_path)
    committed = pd.concat([pd.read_csv(COMMITTED_REFERENCE / n) for n in names])
    assert set(reference["run"]) == set(committed["run"])
    assert set(authors.fully_logged(reference)["run"]) == set(committed["run"]) - {"s10a"}  # 5 points by hand
    write_run(tmp_path / "check", "h_fp32_10", 10, [300.0] * 15)
    write_run(tmp_path / "check", "h_fp32_20", 20, [500.0] * 15)
    text = evidence.render(tmp_path)
    runs = committed["run"].nunique()
    assert f"(Hopper-v5, 30k, 2 runs against their {runs})" in text
    assert f"(Hopper-v5, 30k, 2 runs against their {runs - 1} fully logged)" in text
    assert "Without the hand-noted run s10a" in text and "| runs ours / authors, fully logged |" in text


def test_our_runs_beside_the_authors_name_what_they_trained_on(tmp_path):
    from harness.core.provenance import read_provenance, record_segment, summary

    copy_reference(tmp_path)
    write_run(tmp_path / "check", "h_fp32_10", 10, [300.0] * 15)
    write_run(tmp_path / "check", "h_fp32_20", 20, [500.0] * 15)
    record_segment(tmp_path / "check" / "h_fp32_20", 0, "fp32", 1, "cpu")
    segments = read_provenance(tmp_path / "check" / "h_fp32_20")
    commit, cpu, flags, torch = (summary(segments, name) for name in ("commit", "cpu", "cpu_flags", "torch"))
    assert commit  # a git commit, or the installed package's version
    text = evidence.render(tmp_path).split("## Our A-SILfD against the authors' code")[1]
    assert (f"What our runs trained on (`provenance.json`): `h_fp32_20` at `{commit}` on {cpu} (flags {flags}; "
            f"torch {torch}; fp32); the other 1 trained before runs recorded it.") in text
    # 2 runs against the first reference file's 5: the exact two-sided p is at least 2 / C(7, 2) = 0.095
    assert "With so few runs the two-sided Mann-Whitney p cannot fall below 0.10 at 2 against 5" in text


def test_a_switch_is_compared_seed_by_seed_from_the_first_evaluation_that_differs(tmp_path):
    copy_reference(tmp_path)
    write_run(tmp_path / "check", "d10", 10, [300.0] * 15)
    write_run(tmp_path / "check", "d20", 20, [500.0] * 15)
    write_run(tmp_path / "truncation_terminal", "t10", 10, [300.0] * 15)  # never acted
    write_run(tmp_path / "truncation_terminal", "t20", 20, [500.0] * 12 + [560.0] * 3)  # from the 13th evaluation
    block = evidence.render(tmp_path).split("### Time-limit truncation as terminal")[1].split("##")[0]
    assert "| 10 | never | 300 | 300 | 0 |" in block
    assert "| 20 | 26,037 | 500 | 530 | 30 |" in block  # 20k–31.1k: 3 of its 6 evaluations at +60
    # a 95% t-interval over the two seeds' differences (0 and 30): 15 ± t(0.975, 1) · 15
    assert ("Mean paired difference (terminal − default) over 2 seeds: 15 [-176, 206] (95% t-interval over seeds)"
            in block)


def test_baselines_without_an_asilfd_run_leave_the_figure4_claim_out(tmp_path):
    copy_reference(tmp_path)
    for seed in (10, 20, 30):
        write_run(tmp_path / "baselines", f"dac_Hopper-v5_expert_s{seed}", seed, [100.0] * 15, algo="dac")
    text = evidence.render(tmp_path)
    assert "**Figure 4 at 30k**" not in text and "| dac | 10, 20, 30 |" in text


def test_the_figure4_claim_gives_each_ordering_its_p_and_the_least_p_its_runs_allow(tmp_path):
    copy_reference(tmp_path)
    for seed in (10, 20, 30):
        write_run(tmp_path / "check", f"asilfd_Hopper-v5_expert_fp32_s{seed}", seed, [1000.0 + seed] * 15)
        write_run(tmp_path / "baselines", f"dac_Hopper-v5_expert_s{seed}", seed, [100.0 + seed] * 15, algo="dac")
    for seed in (10, 20):  # above A-SILfD, but 3 against 2 runs cannot reach p 0.05
        write_run(tmp_path / "baselines", f"awac_Hopper-v5_expert_s{seed}", seed, [2000.0] * 15, algo="awac")
    text = evidence.render(tmp_path)
    claim = next(line for line in text.splitlines() if line.startswith("- **Figure 4 at 30k**"))
    assert "2 orderings tested, each holding where a one-sided Mann-Whitney test gives p ≤ 0.05 and P(A > B)" in claim
    assert "A-SILfD > X holds for dac (mean 0.034, p 0.05, lowest possible 0.05)" in claim  # 120 ÷ 3500
    assert "not resolved for awac (mean 0.571, p 1.00, lowest possible 0.10)" in claim


def test_bf16_runs_after_the_cache_fix_are_paired_with_the_runs_before_it(tmp_path):
    copy_reference(tmp_path)
    for seed in (10, 20):
        write_run(tmp_path / "check", f"asilfd_Hopper-v5_expert_bf16_s{seed}", seed, [100.0] * 15, precision="bf16")
    write_run(tmp_path / "bf16_cache_fix", "asilfd_Hopper-v5_expert_bf16_s10", 10, [100.0] * 15, precision="bf16")
    write_run(tmp_path / "bf16_cache_fix", "asilfd_Hopper-v5_expert_bf16_s20", 20, [100.0] * 14 + [160.0],
              precision="bf16")
    fixed = evidence.render(tmp_path).split("### bf16 after the weight-cache fix")[1].split("\n### ")[0]
    assert "#### Hopper-v5" in fixed and "| 10 | never | 100 | 100 | 0 |" in fixed
    assert "| 20 | 30,037 | 100 | 110 | 10 |" in fixed


def test_the_trajectory_bug_is_compared_seed_by_seed_after_the_first_admission(tmp_path):
    copy_reference(tmp_path)
    admitted = [0.0] * 10 + [1.0] * 5  # B_e's first admission shows at the 11th evaluation (22,037)
    for seed, level in ((10, 300.0), (20, 500.0)):
        write_run(tmp_path / "check", f"d{seed}", seed, [level] * 15, buffer__insertions=admitted,
                  buffer__size_e=[3996.0] * 10 + [4600.0] * 5)
        write_run(tmp_path / "trajectory_bug", f"b{seed}", seed, [level] * 10 + [level + 100] * 5,
                  buffer__insertions=admitted, buffer__size_e=[3996.0] * 10 + [25000.0] * 5)
    text = evidence.render(tmp_path)
    summary = text.split("## What reproduces and what does not, so far")[1].split("\n## ")[0]
    assert "(Hopper-v5, 30k, 2 runs against their 5): ours averages 400 against 546 over 10k–20k" in summary
    assert "(Hopper-v5, 30k, 2 runs against their 4 fully logged): ours averages" in summary  # without s10a
    # 20k–31.1k: Welch's interval of 2 runs against 5
    assert "(difference -379 [" in summary and "Not separated from the noise" in summary
    # 20k–31.1k holds evaluations 10–15 (20,037 … 30,037): the bug run is +100 in 5 of its 6
    assert "| 10 | 22,037 | 4600 / 25000 | 22,037 | 300 | 383 | 83 |" in text
    assert "| 20 | 22,037 | 4600 / 25000 | 22,037 | 500 | 583 | 83 |" in text
    assert "Mean paired difference (bug − default) over 2 seeds: 83 [83, 83]" in text
    assert ("In 2 of our 2 runs above B_e first admits an episode before the end (seeds 10, 20: at the "
            "evaluations of steps 22,037, 22,037)") in text


def test_results_md_regenerates_byte_for_byte_from_the_committed_evidence(monkeypatch):
    monkeypatch.chdir(EVIDENCE.parent)  # as the README runs it: paths in RESULTS.md are relative to the checkout
    assert evidence.render(Path("evidence")) == Path("RESULTS.md").read_text()


def test_a_new_study_is_a_folder_with_its_runs_and_a_declaration(tmp_path):
    copy_reference(tmp_path)
    for seed in (10, 20):
        write_run(tmp_path / "check", f"d{seed}", seed, [300.0] * 15)
        write_run(tmp_path / "utd_two", f"u{seed}", seed, [300.0] * 15 if seed == 10 else [300.0] * 12 + [420.0] * 3)
    (tmp_path / "utd_two" / STUDY_FILE).write_text(yaml.safe_dump({
        "kind": "switch", "title": "Two updates per step, seed by seed", "question": "Does utd 2 learn faster?",
        "order": 13, "level": 3, "name": "utd 2", "against": {"from": "check"},
        "windows": [[10000, 20000], [20000, 31100]], "windows_fixed": "after",
        "text": "The same command with `--set utd=2`:"}))
    text = evidence.render(tmp_path)
    block = text.split("### Two updates per step, seed by seed\n\nThe same command with `--set utd=2`:\n\n")[1]
    assert block.index("| 10 | never | 300 | 300 | 0 |") < block.index("## bf16 against fp32")  # at its order
    assert "| 20 | 26,037 | 300 | 360 | 60 |" in block  # 20k–31.1k: 3 of its 6 evaluations at +120
    listed = evidence.listing(tmp_path)
    assert "utd_two/ (order 13, level 3; switch: " in listed and "  question: Does utd 2 learn faster?" in listed
    assert "  windows: 10000–20000, 20000–31100, fixed after the data was seen" in listed


@pytest.mark.parametrize(("folder", "change", "named"), [
    ("truncation_terminal", {"kind": "bogus"}, "kind: expected one of"),
    ("truncation_terminal", {"kind": ["switch"]}, "kind: expected one of"),
    ("truncation_terminal", {"colour": "red"}, "colour: not a key of a switch study"),
    ("truncation_terminal", {"windows_fixed": None}, "windows_fixed: say whether the windows were fixed 'before'"),
    ("truncation_terminal", {"windows_fixed": "maybe"}, "windows_fixed: say whether the windows were fixed"),
    ("truncation_terminal", {"windows": None, "windows_fixed": None}, "windows: a switch study scores its runs"),
    ("truncation_terminal", {"windows": [[20000, 10000]]}, "windows: expected a list of [first step, last step]"),
    ("truncation_terminal", {"level": 2.0}, "level: expected 2, 3 or 4"),
    ("truncation_terminal", {"runs": []}, "runs: expected a list of sources"),
    ("truncation_terminal", {"runs": [{"from": "/etc"}]}, "runs: [0]: from: expected a folder under the evidence"),
    ("truncation_terminal", {"runs": [{"from": "../outside"}]}, "runs: [0]: from: expected a folder under the"),
    ("truncation_terminal", {"against": {"from": "check", "where": {"colour": "red"}}},
     "against: where: no column 'colour'"),
    ("truncation_terminal", {"against": {"form": "check"}}, "against: unknown key 'form'"),
    ("truncation_terminal", {"columns": [[1]]}, "columns: [0]: expected one of first_admission"),
    ("truncation_terminal", {"name": None}, "name: missing (a switch study needs it)"),
    ("truncation_terminal", {"text": "{nothing}"}, "text: its {...} may name admissions only"),
    ("truncation_terminal", {"text": "{admissions.x}"}, "text: its {...} may name admissions only"),
    ("truncation_terminal", {"title": 3}, "title: expected text"),
    ("fidelity", {"ranking": ["asilfd"]}, "ranking: expected a list of at least 2"),
    ("fidelity", {"checkpoints": ["50k"]}, "checkpoints: [0]: expected a positive whole number"),
    ("fidelity", {"curve_every": 0}, "curve_every: expected a positive whole number"),
    ("fidelity", {"tasks": ["Hoper-v5"]}, "tasks: [0]: expected a task"),
    ("fidelity", {"tasks": ["Hopper-v5", "Hopper-v5"]}, "tasks: lists a value twice"),
    ("fidelity", {"runs": [{"from": "fidelity"}]}, "runs: not a key of a sweep study"),
    ("fidelity_paper_text", {"window_size": -5}, "window_size: expected a positive whole number"),
    ("fidelity_paper_text", {"windows_fixed": None}, "windows_fixed: say whether the windows were fixed"),
    ("table1_paper_text", {"seeds": ["10"]}, "seeds: [0]: expected a seed"),
    ("table1_paper_text", {"method": "ppo"}, "method: expected one of"),
    ("table1_paper_text", {"final_steps": 0}, "final_steps: expected a positive whole number"),
    ("baselines", {"beside": {"from": "check"}}, "beside: method: expected text"),
    ("reference", {"theirs": [{"from": "reference", "described": "{x}"}]}, "theirs: described: its {...} may name"),
    ("reference", {"theirs": [{"from": "nowhere", "described": "runs"}]}, "theirs: no CSV of runs in nowhere"),
])
def test_a_bad_declaration_is_refused_naming_its_file_and_key_and_nothing_is_written(tmp_path, folder, change,
                                                                                   named):
    copy_reference(tmp_path)
    write_run(tmp_path / "check", "d10", 10, [300.0] * 15)
    declaration = tmp_path / folder / STUDY_FILE
    data = {**yaml.safe_load(declaration.read_text()), **change}
    declaration.write_text(yaml.safe_dump({k: v for k, v in data.items() if v is not None}))
    out = tmp_path / "RESULTS.md"
    out.write_text("kept")
    assert evidence.main([str(tmp_path), "--out", str(out)]) == 2
    assert out.read_text() == "kept"
    with pytest.raises(HarnessError) as e:
        evidence.render(tmp_path)
    assert str(e.value).startswith(f"{declaration}: ") and named in str(e.value), str(e.value)


def test_a_root_without_studies_is_refused_instead_of_writing_an_empty_results_md(tmp_path):
    with pytest.raises(HarnessError, match="not a folder of evidence"):
        evidence.render(tmp_path / "nowhere")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(HarnessError, match="no study.yaml under it"):
        evidence.render(empty)


def test_a_declaration_that_is_not_yaml_is_refused(tmp_path):
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / STUDY_FILE).write_text("kind: [unclosed")
    with pytest.raises(HarnessError, match=r"broken/study.yaml: not readable YAML"):
        evidence.render(tmp_path)


def test_table1s_column_gives_each_finished_seeds_surpass_step_and_performance_beside_the_papers(tmp_path):
    copy_reference(tmp_path)
    sweep = tmp_path / "table1_paper_text"
    write_trial(sweep, "asilfd", 10, 3675.0, steps=40_000, name="s10")  # 1.05 from the start
    write_trial(sweep, "asilfd", 20, 3325.0, steps=40_000, name="s20")  # 0.95: never above 3500
    write_trial(sweep, "asilfd", 30, 9999.0, steps=40_000, name="s30", finished=False)  # still training
    write_trial(sweep, "redq", 10, 100.0, steps=40_000, name="r10")  # another method: not A-SILfD's column
    text = evidence.render(tmp_path)
    block = text.split("## Table 1's A-SILfD column at 500k steps")[1]
    # seed mean 3500 is not above 3500: "No"; evaluated performance (3675 + 3325) / 2 / 3500 = 1.00, its
    # t-interval 1.00 ± t(0.975, 1 dof) · sd / √2 = 1.00 ± 12.706 · 0.0707 / 1.414 = 1.00 ± 0.635
    assert ("| Hopper-v5 | 2 of 3 (10, 20) | No (2.0k / No) | 180k | 1.00 [0.36, 1.64] (1.05 / 0.95) | 1.05 | "
            "50% (100% / 0%) | seed 30: unfinished at 40k |") in block
    assert "| Walker2d-v5 | 0 of 3 | – | 130k | – | 1.43 | – | seeds 10, 20, 30: none committed |" in block
    assert "9999" not in text
    summary = text.split("## What reproduces and what does not, so far")[1].split("\n## ")[0]
    assert ("- **Table 1's A-SILfD column, paper text, 40k steps** (Hopper-v5, 2 of 3 seeds finished): does not "
            "stay above the basic reward 3500 (per seed 2.0k / No; the paper: 180k); evaluated performance 1.00 "
            "(95% t-interval [0.36, 1.64]; per seed 1.05 / 0.95) against the paper's 1.05; 50% of its evaluations "
            "in the last 100k are above the basic reward (per seed 100% / 0%).") in summary
    assert "no finished seed yet on Walker2d-v5, HalfCheetah-v5, Ant-v5." in summary


def test_table1s_column_shows_where_a_curve_settled_when_it_surpasses_only_at_the_end(tmp_path):
    """A curve at 3400 whose last three evaluations are 3700 surpasses 3500 from 38k by Table 1's rule;
    the share of its last 20k above the line (three of ten evaluations) says it settled below it."""
    copy_reference(tmp_path)
    sweep = tmp_path / "table1_paper_text"
    declaration = sweep / STUDY_FILE
    declaration.write_text(declaration.read_text().replace("final_steps: 100000", "final_steps: 20000"))
    write_trial(sweep, "asilfd", 10, 3400.0, steps=40_000, name="s10")
    metrics = sweep / "trials" / "s10" / "metrics.csv"
    frame = pd.read_csv(metrics)
    frame.loc[frame.index[-3:], "eval/return_mean"] = 3700.0
    frame.to_csv(metrics, index=False)
    text = evidence.render(tmp_path)
    assert "| 38k (38k) | 180k | 1.06 (1.06) | 1.05 | 30% (30%) |" in text.split("## Table 1's A-SILfD column")[1]
    assert ("surpasses the basic reward 3500 from 38k (per seed 38k; the paper: 180k); evaluated performance 1.06 "
            "(per seed 1.06) against the paper's 1.05; 30% of its evaluations in the last 20k are above the basic "
            "reward (per seed 30%).") in text


def write_rising(sweep: Path, seed: int, base: float, steps: int, name: str, above_80k: float | None = None) -> None:
    """A HalfCheetah-v5 A-SILfD trial whose evaluation at grid step x returns base + x / 1000, logged at
    x (its episodes never end early), and ``above_80k`` after 80k where given."""
    write_trial(sweep, "asilfd", seed, 0.0, task="HalfCheetah-v5", steps=steps, name=name, offset=0)
    metrics = sweep / "trials" / name / "metrics.csv"
    frame = pd.read_csv(metrics)
    frame["eval/return_mean"] = base + frame["step"] / 1000
    if above_80k is not None:
        frame.loc[frame["step"] > 80_000, "eval/return_mean"] = above_80k
    frame.to_csv(metrics, index=False)


def test_the_defaults_on_cheetah_and_ant_sit_beside_the_paper_text_trials_cut_at_their_budget(tmp_path):
    """HalfCheetah-v5 (basic reward 6000): defaults of 80k at 6100 / 6200 / 5800 + x/1000 against paper text
    at 5000 / 5100 / 5200 + x/1000, 40k longer and far above the line after 80k. Windows of 40k by grid step:
    [0, 40k) holds x = 2k…38k (mean x/1000 = 20), the last [40k, 80k] x = 40k…80k (60), so the evaluation
    at 40k counts once and the one at the budget counts. Trials are named against their seeds' order."""
    copy_reference(tmp_path)
    for seed, default, paper_text in ((10, 6100.0, 5000.0), (20, 6200.0, 5100.0), (30, 5800.0, 5200.0)):
        write_rising(tmp_path / "defaults_cheetah_ant", seed, default, 80_000, name=f"t{40 - seed}")
        write_rising(tmp_path / "table1_paper_text", seed, paper_text, 120_000, name=f"t{40 - seed}",
                     above_80k=9999.0)
    text = evidence.render(tmp_path)
    block = text.split("## The authors' defaults of A-SILfD on HalfCheetah-v5 and Ant-v5")[1].split("\n## ")[0]
    assert "| window | paper text per run (mean) | default per run (mean) |" in block
    assert "| 0k–40k | 5020 / 5120 / 5220 (5120) | 6120 / 6220 / 5820 (6053) |" in block
    assert "| 40k–80k | 5060 / 5160 / 5260 (5160) | 6160 / 6260 / 5860 (6093) |" in block
    # the seed mean of the defaults, 6033 + x/1000, is above 6000 from the start; seed 30 never is
    assert ("| surpass 6000 by 80k, seed mean (per run); the paper's A-SILfD: 120k | No (No / No / No) | "
            "2.0k (2.0k / 2.0k / No) |") in block
    assert "### Ant-v5\n\nNo finished default trial on Ant-v5 yet." in block
    summary = text.split("## What reproduces and what does not, so far")[1].split("\n## ")[0]
    # Ant has no trial, so only HalfCheetah's two windows were tested; 3 separated runs a side give p 0.05.
    assert ("- **The authors' defaults against the paper-text configuration** (HalfCheetah-v5, default > paper text, "
            "mean evaluation return per window, 2 windows tested in the section, each at p ≤ 0.05 without a "
            "correction for testing several; every window was fixed before these runs): 0k–40k 6053 (3 runs) "
            "against 5120 (3 runs), p 0.05, lowest possible 0.05: holds; 40k–80k 6093 (3 runs) against 5160 (3 runs), "
            "p 0.05, lowest possible 0.05: holds; "
            "surpass the basic reward 6000 by 80k: default 2.0k (2.0k / 2.0k / No), paper text No (No / No / No) "
            "(the paper's A-SILfD: 120k).") in summary
    assert "Ant-v5, default > paper text" not in summary


def test_a_side_of_a_window_comparison_with_two_trials_of_one_seed_is_refused(tmp_path):
    copy_reference(tmp_path)
    for name in ("first", "again"):
        write_rising(tmp_path / "defaults_cheetah_ant", 10, 6100.0, 80_000, name=name)
    with pytest.raises(HarnessError, match=r"defaults_cheetah_ant/study.yaml.*name.*more than one finished trial "
                                           r"of seed 10"):
        evidence.render(tmp_path)

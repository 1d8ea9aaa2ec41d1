"""Every run says with what code, on what CPU and in what precision its steps ran (provenance.json)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
import torch

from algorithms.precision import cpu_flags
from harness.core import provenance
from harness.core.rundir import PROVENANCE_FILE
from harness.core.validate import CorruptFile
from harness.trial.trainer import Trainer
from tests.test_trainer import tiny_run, train

REPO = Path(__file__).resolve().parents[1]


def test_a_run_records_its_code_machine_and_precision(tmp_path, demos_dir):
    train(tiny_run(demos_dir, steps=300), tmp_path / "r")
    (first,) = provenance.read_provenance(tmp_path / "r")
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:  # a git checkout (CI clones one)
        assert first["commit"] == head.stdout.strip() and isinstance(first["dirty"], bool)
    assert first["from_step"] == 0 and first["precision"] == "fp32" and first["threads"] == 1
    assert first["device"] == "cpu" and first["torch"] == torch.__version__
    assert set(first["cpu_flags"]) <= cpu_flags() and first["cpu"] and first["cpu_id"] == provenance.cpu_id()


def test_a_resume_adds_a_segment_from_its_checkpoint(tmp_path, demos_dir):
    run_dir = tmp_path / "r"
    train(tiny_run(demos_dir, steps=300, checkpoint_every=150), run_dir)
    trainer = Trainer.resume(run_dir, steps=450, progress=False)
    resumed_at = trainer.step
    trainer.train()
    segments = provenance.read_provenance(run_dir)
    assert [s["from_step"] for s in segments] == [0, resumed_at] and resumed_at > 0


def test_steps_redone_after_a_checkpoint_drop_the_segments_that_ran_them(tmp_path):
    for step in (0, 500, 900):
        provenance.record_segment(tmp_path, step, "fp32", 1, "cpu")
    provenance.record_segment(tmp_path, 600, "bf16", 2, "cpu")  # resumed from the checkpoint at 600
    segments = provenance.read_provenance(tmp_path)
    assert [(s["from_step"], s["precision"]) for s in segments] == [(0, "fp32"), (500, "fp32"), (600, "bf16")]
    assert provenance.summary(segments, "precision") == "fp32 + bf16"


def test_summary_shortens_commits_and_marks_a_dirty_tree():
    segments = [{"commit": "a" * 40, "dirty": False}, {"commit": "b" * 40, "dirty": True}, {"commit": None}]
    assert provenance.summary(segments, "commit") == "aaaaaaa + bbbbbbb+dirty"
    assert provenance.summary([], "cpu") == ""
    # an installed package, no checkout: its version names the code
    assert provenance.summary([{"commit": None, "version": "0.1.0"}], "commit") == "version 0.1.0"
    assert provenance.summary([{"cpu_flags": ["avx2", "avx512_bf16"]}, {"cpu_flags": []}], "cpu_flags") == (
        "avx2 avx512_bf16 + none")


def test_a_cpu_is_told_apart_by_its_family_and_model_where_they_are_recorded(tmp_path):
    # two generations behind one KVM model name, and a run recorded before cpu_id existed
    segments = [{"cpu": "AMD EPYC"}, {"cpu": "AMD EPYC", "cpu_id": "family 23 model 1"},
                {"cpu": "AMD EPYC", "cpu_id": "family 25 model 1"}]
    assert provenance.summary(segments, "cpu") == (
        "AMD EPYC + AMD EPYC (family 23 model 1) + AMD EPYC (family 25 model 1)")
    two_cpus = "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 1\n" \
               "model name\t: AMD EPYC\n\nprocessor\t: 1\ncpu family\t: 23\nmodel\t\t: 49\n"
    (tmp_path / "cpuinfo").write_text(two_cpus)
    assert provenance.cpu_id(tmp_path / "cpuinfo") == "family 25 model 1"  # the first CPU's
    assert provenance.cpu_model(tmp_path / "cpuinfo") == "AMD EPYC"
    (tmp_path / "cpuinfo").write_text("processor\t: 0\nCPU implementer\t: 0x41\nCPU part\t: 0xd0c\n")
    assert provenance.cpu_id(tmp_path / "cpuinfo") is None  # an ARM CPU names itself otherwise
    assert provenance.cpu_id(tmp_path / "absent") is None


def test_a_run_made_before_provenance_has_none_and_a_corrupt_file_is_named(tmp_path):
    assert provenance.read_provenance(tmp_path) == []
    (tmp_path / PROVENANCE_FILE).write_text('{"segments": 3}')
    with pytest.raises(CorruptFile, match="segments"):
        provenance.read_provenance(tmp_path)
    (tmp_path / PROVENANCE_FILE).write_text("{")
    with pytest.raises(CorruptFile, match="not valid JSON"):
        provenance.read_provenance(tmp_path)


def test_the_file_is_plain_json(tmp_path):
    provenance.record_segment(tmp_path, 0, "fp32", 1, "cpu")
    assert json.loads((tmp_path / PROVENANCE_FILE).read_text())["segments"][0]["cpu"] == provenance.cpu_model()

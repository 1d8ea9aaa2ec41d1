"""Hostile cases of runs, sweeps and studies (issue 24, items 2 and 3): work lost or state left
wrong, and hangs. Each refusal is one line on stderr, exit 2, with every directory involved as
it was; a stop saves what it can and says how to continue."""

from __future__ import annotations

import csv
import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from harness.cli import main
from harness.rundir import NOT_DETERMINISTIC, read_status

TINY = ["--set", "hidden=[16,16]", "--set", "num_critics=2", "--set", "batch_size=16",
        "--set", "start_steps=50"]


def tree_hash(root: Path) -> str:
    """Every file's path and bytes under ``root`` (and every directory's path)."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        digest.update(str(path.relative_to(root)).encode() + b"\0")
        if path.is_file():
            digest.update(path.read_bytes())
    return digest.hexdigest()


def refused(capsys, argv: list[str], dirs: list[Path], *needles: str) -> str:
    """Run the CLI; assert exit 2, one error line holding ``needles``, ``dirs`` unchanged."""
    before = [tree_hash(d) if d.exists() else None for d in dirs]
    code = main(argv)
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (code, out, err)
    assert len(lines) == 1 and lines[0].startswith("harness: error:"), lines
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert [tree_hash(d) if d.exists() else None for d in dirs] == before, "a directory changed"
    return lines[0]


def rows(run_dir: Path) -> list[dict[str, str]]:
    path = run_dir / "metrics.csv"
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in NOT_DETERMINISTIC} for row in csv.DictReader(f)]


# ---------------------------------------------------------------------- harness run: SIGINT, SIGTERM
@pytest.mark.slow
def test_a_signalled_run_saves_its_step_says_how_to_resume_and_resumes_bit_identical(tmp_path, capsys, demos_dir):
    """SIGTERM and SIGINT to `harness run` between checkpoints (only checkpoint 0 exists): each
    saves a checkpoint and status.json at the step it came, prints that and the resume command,
    exits 143 / 130; the resumed runs equal an uninterrupted one, metric for metric, weight for
    weight."""
    args = ["--demos-dir", str(demos_dir), "--steps", "800", "--eval-every", "400", "--eval-episodes", "1",
            "--checkpoint-every", "100000", "--threads", "1", "--no-progress", *TINY]
    assert main(["run", *args, "--out", str(tmp_path / "whole")]) == 0
    capsys.readouterr()
    for signum, code in ((signal.SIGTERM, 143), (signal.SIGINT, 130)):
        out = tmp_path / signal.Signals(signum).name
        proc = subprocess.Popen([sys.executable, "-m", "harness.cli", "run", *args, "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            deadline = time.time() + 180
            while time.time() < deadline and not rows(out):
                assert proc.poll() is None, proc.communicate()
                time.sleep(0.05)
            assert rows(out), "the run made no evaluation in time"
            proc.send_signal(signum)
            stdout, stderr = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == code, (proc.returncode, stderr)
        status = read_status(out)
        step = torch.load(out / "checkpoint.pt", weights_only=True)["loop"]["step"]
        assert status == {"status": "running", "step": step} and 400 <= step < 800, status
        assert f"stopped by {signal.Signals(signum).name} at step {step}: saved {out / 'checkpoint.pt'}" in stderr
        assert f"continue with: harness run --resume {out}\n" in stderr
        assert "Traceback" not in stderr
        assert main(["run", "--resume", str(out), "--no-progress"]) == 0
        capsys.readouterr()
        assert rows(out) == rows(tmp_path / "whole")
        a = torch.load(out / "actor.pt", weights_only=True)
        b = torch.load(tmp_path / "whole" / "actor.pt", weights_only=True)
        assert all(torch.equal(a[k], b[k]) for k in a)

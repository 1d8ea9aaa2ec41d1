"""benchmarks/trial_time.py runs its trials in worker processes: one that fails is named, not waited for."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "trial_time.py"


def test_a_failed_trial_ends_the_benchmark_with_its_error(tmp_path):
    # No demonstrations in the folder and no server to fetch them from: each trial fails at start-up.
    env = {**os.environ, "HARNESS_DEMOS_DIR": str(tmp_path), "HARNESS_DEMOS_URL": "http://127.0.0.1:9"}
    done = subprocess.run([sys.executable, str(SCRIPT), "--steps", "10", "--concurrent", "2"],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode != 0
    assert "the trial with seed 10 failed: FetchError" in done.stderr
    assert "the trial with seed 20 failed: FetchError" in done.stderr

"""benchmarks/trial_time.py runs its trials in worker processes: one that fails or dies is named,
not waited for."""

from __future__ import annotations

import os
import signal
import socket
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


def worker_pids(parent: int) -> list[int]:
    """The multiprocessing spawn children of ``parent`` (Linux /proc)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (stat.parent / "cmdline").read_bytes()
        except (OSError, ValueError, IndexError):
            continue  # the process ended while we looked
        if ppid == parent and b"spawn_main" in cmdline:
            pids.append(int(stat.parent.name))
    return pids


def test_a_worker_killed_by_a_signal_ends_the_benchmark(tmp_path):
    # A server that accepts and never answers holds the trial in its demonstration download, so
    # the test knows its worker is alive and busy when it kills it.
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(120)
    env = {**os.environ, "HARNESS_DEMOS_DIR": str(tmp_path),
           "HARNESS_DEMOS_URL": f"http://127.0.0.1:{server.getsockname()[1]}"}
    proc = subprocess.Popen([sys.executable, str(SCRIPT), "--steps", "10", "--concurrent", "1"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        held, _ = server.accept()
        workers = worker_pids(proc.pid)
        assert len(workers) == 1, workers
        os.kill(workers[0], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
        server.close()
    held.close()
    assert proc.returncode != 0
    assert "the trial with seed 10 failed: a worker process died" in stderr

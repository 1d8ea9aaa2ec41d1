"""Shared test fixtures: the paper's demo files and tiny run configurations."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

# ../shared/demos beside the checkout (CI lays it out the same way); HARNESS_DEMOS_DIR wins.
SHARED_DEMOS = Path(__file__).resolve().parents[2] / "shared" / "demos"
DEMOS_DIR = Path(os.environ.get("HARNESS_DEMOS_DIR", SHARED_DEMOS))

# A small network and buffer warm-up so that a real training run takes seconds.
TINY_PARAMS = {
    "hidden": [32, 32],
    "num_critics": 3,
    "batch_size": 32,
    "start_steps": 100,
}


@pytest.fixture(autouse=True)
def no_network_fetch(monkeypatch):
    """A test that finds a demo set missing must never reach the internet: fetches go to a
    loopback port where nothing listens (tests that fetch start their own local server)."""
    monkeypatch.setenv("HARNESS_DEMOS_URL", "http://127.0.0.1:9")


@pytest.fixture(scope="session")
def demos_dir() -> Path:
    """The paper's demo files. Without them the tests that need them are skipped, saying how to
    provide them, and the rest still run; CI (``.ci/run``) refuses to start without them, so a
    skip there cannot hide a failure."""
    if not (DEMOS_DIR / "opolo_expert").is_dir():
        pytest.skip(f"needs the paper's demo files: set HARNESS_DEMOS_DIR to a folder holding them (not found at "
                    f"{DEMOS_DIR}), or fetch them with `HARNESS_DEMOS_DIR=DIR harness demos fetch`")
    return DEMOS_DIR


@pytest.fixture
def one_thread():
    """Torch on one thread for the test (the trainer's tests pin it themselves)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def demos(demos_dir):
    """One Hopper-v5 expert trajectory of the paper's (~1000 transitions)."""
    from harness.demos import load_demos
    from harness.tasks import get_task

    return load_demos("expert", get_task("Hopper-v5"), demos_dir).select([0])

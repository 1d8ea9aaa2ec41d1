"""Shared test fixtures: the paper's demo files and tiny run configurations."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
import torch

from harness.demos.naming import DEMOS_DIR_ENV, FOLDERS, default_demos_dir
from harness.demos.sources import select_sources

DEMOS_DIR = default_demos_dir()
"""The paper's demo files, where ``harness`` looks for them: ``pytest --demos-dir DIR``, else
``$HARNESS_DEMOS_DIR``, else the user cache directory (``harness demos fetch`` fills it)."""
PAPER_FILES = select_sources(qualities=tuple(FOLDERS))
"""every upstream file the tests read: expert, imperfect and the authors' mixed sets"""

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


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--demos-dir", help="directory of demo sets for the tests (default $HARNESS_DEMOS_DIR, else "
                                         "the user cache, as harness)")


def pytest_configure(config: pytest.Config) -> None:
    global DEMOS_DIR
    option = config.getoption("--demos-dir")
    if option:  # through the environment, so the harness commands and Ray workers the tests start agree
        os.environ[DEMOS_DIR_ENV] = str(Path(option).expanduser().resolve())
    DEMOS_DIR = default_demos_dir()
    # The signal tests send SIGINT to runs in this process and in its children. A suite started in
    # the background by a shell without job control (`nohup pytest &`) inherits SIGINT ignored, and
    # the harness keeps an ignored signal ignored, as Python does, so those runs would never stop.
    # Ctrl-C reaching a run is what the tests are about: let it reach this process, whose children
    # then start with the default disposition.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # Ray runs its workers at niceness 15 (docs/sweeps.md). Under `pytest -n`, a Ray test's trials
    # would then wait whenever another test process is busy, and a test of the suite's longest path
    # would take many times its own time: the tests' clusters run their workers at their own priority.
    os.environ.setdefault("RAY_worker_niceness", "0")


def require_demo_files(demos_dir: Path) -> Path:
    """``demos_dir`` when it holds every paper file the tests read. Otherwise the test is skipped
    with a reason that says how to provide them, so the rest of the suite still runs; under CI
    (``$CI`` set; ``.ci/run`` also refuses to start without them) it fails instead, so that a skip
    there cannot hide a failure."""
    missing = [s for s in PAPER_FILES if not (demos_dir / s.folder / s.filename).is_file()]
    if missing:
        reason = (f"needs the paper's demo files: {len(missing)} of {len(PAPER_FILES)} missing in {demos_dir} (e.g. "
                  f"{missing[0].folder}/{missing[0].filename}); fetch them with `harness demos fetch --demos-dir "
                  f"{demos_dir} --quality expert --quality imperfect --quality authors_mix`, or name a folder that "
                  f"holds them with `pytest --demos-dir DIR` or ${DEMOS_DIR_ENV}")
        if os.environ.get("CI"):
            pytest.fail(f"CI: {reason}", pytrace=False)
        pytest.skip(reason)
    return demos_dir


@pytest.fixture(scope="session")
def demos_dir() -> Path:
    """The paper's demo files (``require_demo_files``)."""
    return require_demo_files(DEMOS_DIR)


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
    from harness.core.tasks import get_task
    from harness.demos import load_demos

    return load_demos("expert", get_task("Hopper-v5"), demos_dir).select([0])

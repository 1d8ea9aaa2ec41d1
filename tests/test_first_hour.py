"""What a new user meets first: a quiet environment start-up, nothing written into the working
directory by MuJoCo, and one rule for where the demo files are."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pandas as pd
import pytest

from harness.core.tasks import get_task
from harness.demos.naming import DEMOS_DIR_ENV, default_demos_dir
from harness.trial.envs import make_env
from tests import conftest


def test_a_made_env_prints_no_settotalmass_warning_and_writes_no_mujoco_log(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    env = make_env(get_task("HalfCheetah-v5"))  # the one model with <compiler settotalmass>
    env.reset(seed=0)
    env.close()
    out, err = capfd.readouterr()
    assert "settotalmass" not in out + err
    assert list(tmp_path.iterdir()) == []  # MuJoCo's handler would have written MUJOCO_LOG.TXT here


def test_other_mujoco_warnings_still_reach_stderr(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    env = make_env(get_task("Hopper-v5"))
    env.reset(seed=0)
    model, data = env.unwrapped.model, env.unwrapped.data
    data.qpos[:] = np.nan
    mujoco.mj_step(model, data)
    env.close()
    _, err = capfd.readouterr()
    assert "WARNING: Nan, Inf or huge value in QPOS" in err
    assert list(tmp_path.iterdir()) == []


def _configured_demos_dir(demos_dir_option: str | None) -> Path:
    """conftest's DEMOS_DIR after pytest's start-up with ``--demos-dir`` (None: not given)."""
    conftest.pytest_configure(SimpleNamespace(getoption=lambda name: demos_dir_option))
    return conftest.DEMOS_DIR


@pytest.fixture
def clean_demos_env(monkeypatch, tmp_path):
    """No $HARNESS_DEMOS_DIR, a user cache directory of the test's own; conftest's DEMOS_DIR and
    the environment come back afterwards."""
    monkeypatch.setattr(conftest, "DEMOS_DIR", conftest.DEMOS_DIR)
    monkeypatch.delenv(DEMOS_DIR_ENV, raising=False)
    monkeypatch.delenv("CI", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path


def test_the_tests_look_for_demos_where_the_harness_does(clean_demos_env, monkeypatch):
    tmp_path = clean_demos_env
    # nothing given: the user cache directory, as `harness run`
    assert _configured_demos_dir(None) == tmp_path / "cache" / "asilfd-harness" / "demos" == default_demos_dir()

    monkeypatch.setenv(DEMOS_DIR_ENV, str(tmp_path / "from_env"))
    assert _configured_demos_dir(None) == tmp_path / "from_env"

    # pytest --demos-dir wins, and reaches the harness commands the tests start through the environment
    assert _configured_demos_dir(str(tmp_path / "from_option")) == tmp_path / "from_option"
    assert os.environ[DEMOS_DIR_ENV] == str(tmp_path / "from_option")


def test_missing_demo_files_skip_saying_where_and_how_to_fetch_them(clean_demos_env, monkeypatch):
    demos = clean_demos_env / "demos"
    with pytest.raises(pytest.skip.Exception) as skipped:
        conftest.require_demo_files(demos)
    assert f"missing in {demos}" in str(skipped.value)
    assert f"harness demos fetch --demos-dir {demos} --quality expert" in str(skipped.value)

    monkeypatch.setenv("CI", "true")  # under CI the same absence fails the test
    with pytest.raises(pytest.fail.Exception, match="CI: needs the paper's demo files"):
        conftest.require_demo_files(demos)

    for source in conftest.PAPER_FILES:  # every file there: no skip
        (demos / source.folder).mkdir(parents=True, exist_ok=True)
        (demos / source.folder / source.filename).touch()
    assert conftest.require_demo_files(demos) == demos


def test_a_single_seed_is_one_seed_per_line():
    from reports.pdf import curve_notes

    def note(seeds: list[int]) -> str:
        table = pd.DataFrame({"seeds_with_data": seeds, "complete": True})
        return curve_notes(SimpleNamespace(budget=1000), table)[0]

    assert "; 1 seed per line;" in note([1])
    assert "; 1 to 3 seeds per line;" in note([1, 3])
    assert "; 3 seeds per line;" in note([3, 3])


def test_the_statistics_page_of_a_single_run_says_what_the_comparison_lacks():
    from reports.figures import stats_figure
    from reports.stats import SCORES

    aggregate = pd.DataFrame([{"method": "asilfd", "label": "A-SILfD", "score": score, "statistic": statistic,
                               "estimate": 0.1, "ci_low": 0.1, "ci_high": 0.1, "runs": 1, "strata": 1}
                              for score in SCORES for statistic in ("IQM", "Mean")])
    improvement = pd.DataFrame(columns=["reference", "other", "score", "probability", "ci_low", "ci_high", "strata"])
    fig = stats_figure(aggregate, improvement, {"asilfd": "C0"}, [])
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert not any("no A-SILfD" in t for t in texts)  # there is an A-SILfD run; what is missing is another method
    assert sum("and of another method on the same task and demos" in t for t in texts) == len(SCORES)

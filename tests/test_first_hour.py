"""What a new user meets first: a quiet environment start-up, nothing written into the working
directory by MuJoCo, and one rule for where the demo files are."""

from __future__ import annotations

import mujoco
import numpy as np

from harness.envs import make_env
from harness.tasks import get_task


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

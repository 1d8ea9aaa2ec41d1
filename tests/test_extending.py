"""The recipe of docs/extending.md, followed by a test: a method defined outside the harness (a
class and a registry entry, nothing else) runs through ``harness run``, a one-trial sweep on Ray
and ``harness report``. If adding a method ever needs another file, this test fails first."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from harness.cli import main
from harness.trial.registry import ALGORITHMS, PLUGINS_ENV

REPO = Path(__file__).resolve().parents[1]

# The whole method, as docs/extending.md describes one: a class and a registry entry.
TOY_METHOD = '''
"""Toy BC: a linear policy fitted to the demonstrations by least squares, then frozen."""

from dataclasses import dataclass

import numpy as np
import torch

from algorithms.base import Algorithm
from algorithms.networks import Actor
from harness.trial.registry import AlgoEntry, register


@dataclass(frozen=True)
class ToyBCConfig:
    bc_steps: int = 100
    """Adam steps of behaviour cloning on the demonstrations, before the first environment step"""
    lr: float = 0.01
    """Adam learning rate"""
    hidden: tuple[int, ...] = ()
    """hidden layers of the policy (none: linear)"""


class ToyBC(Algorithm):
    uses_demos = True
    Config = ToyBCConfig

    def __init__(self, obs_dim, act_dim, act_limit, cfg, seed, device="cpu"):
        torch.manual_seed(seed)
        self.cfg, self.pretrain_steps_done = cfg, 0
        self.actor = Actor(obs_dim, act_dim, cfg.hidden, act_limit)
        self.optimizer = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr)

    def pretrain(self, demos):
        obs, actions = torch.as_tensor(demos.obs), torch.as_tensor(demos.actions)
        for _ in range(self.cfg.bc_steps):
            loss = ((self.actor(obs) - actions) ** 2).mean()
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
        self.pretrain_steps_done = self.cfg.bc_steps
        return {"bc_loss": loss.item()}

    def act(self, obs, explore):
        with torch.no_grad():
            return self.actor(torch.as_tensor(obs, dtype=torch.float32)).numpy().astype(np.float32)

    def observe(self, transition):
        pass

    def end_episode(self):
        pass

    def update(self):
        return {}

    def stats(self):
        return {}

    def state_dict(self):
        return {"actor": self.actor.state_dict(), "optimizer": self.optimizer.state_dict(),
                "pretrain_steps_done": self.pretrain_steps_done}

    def load_state_dict(self, state):
        self.actor.load_state_dict(state["actor"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.pretrain_steps_done = state["pretrain_steps_done"]

    def actor_state_dict(self):
        return self.actor.state_dict()


register("toy_bc", AlgoEntry("toy_method:ToyBC", "a linear policy cloned from the demos, then frozen", "Toy BC"))
'''

BUDGET = {"steps": 300, "eval_every": 150, "eval_episodes": 2, "checkpoint_every": 150}


@pytest.fixture
def toy(tmp_path, monkeypatch):
    """The toy method's module on the path of this process and of the processes it starts."""
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "toy_method.py").write_text(TOY_METHOD)
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(folder), str(REPO)]))
    monkeypatch.setenv(PLUGINS_ENV, "toy_method")
    importlib.import_module("toy_method")
    yield folder
    ALGORITHMS.pop("toy_bc", None)
    sys.modules.pop("toy_method", None)


def test_a_method_defined_outside_the_harness_runs_sweeps_and_reports(toy, tmp_path, demos_dir, capsys):
    # harness run
    out = tmp_path / "run"
    assert main(["run", "--algo", "toy_bc", "--task", "Hopper-v5", "--demos", "expert", "--demos-dir",
                 str(demos_dir), "--steps", "300", "--eval-every", "150", "--eval-episodes", "2",
                 "--threads", "1", "--out", str(out), "--no-progress", "--set", "bc_steps=50"]) == 0
    rows = (out / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 and (out / "actor.pt").is_file()
    assert main(["algos", "toy_bc"]) == 0 and "bc_steps" in capsys.readouterr().out

    # a one-trial sweep on Ray, in a fresh process whose workers find the method via $HARNESS_PLUGINS
    sweep_file = tmp_path / "toy.yaml"
    sweep_file.write_text(yaml.safe_dump({
        "name": "toy", "algorithms": ["toy_bc"], "tasks": ["Hopper-v5"], "demos": ["expert"], "seeds": [1],
        "params": {"toy_bc": {"bc_steps": 50}}, "budget": "tiny", "budgets": {"tiny": BUDGET}}))
    storage = tmp_path / "results"
    result = subprocess.run([sys.executable, "-m", "harness.cli", "sweep", str(sweep_file), "--storage", str(storage),
                             "--demos-dir", str(demos_dir), "--no-tracking"],
                            capture_output=True, text=True, cwd=REPO, timeout=600)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    trial = storage / "toy" / "trials" / "toy_bc_Hopper-v5_expert_s1"
    assert len((trial / "metrics.csv").read_text().splitlines()) == 1 + 2

    # harness report: the method's registered label is what the tables show
    report = tmp_path / "report" / "report.pdf"
    assert main(["report", "toy", "--storage", str(storage), "--out", str(report), "--reps", "50"]) == 0
    trials_table = (report.with_suffix("") / "trials.md").read_text()
    assert "| toy_bc | Toy BC |" in trials_table  # method, label: the entry's label
    assert report.stat().st_size > 1000

"""One run of the paper authors' own A-SILfD code on Gymnasium's Hopper-v5, for the comparison
with ours (RESULTS.md). Their code is not in this repository: PATH is a
checkout of github.com/ccclll777/A-SILfD (read at e731187).

    python evidence/authors_runs/run.py --authors PATH --seed 40 --steps 30000 \
        --out evidence/authors_runs/s40a.csv

What runs is theirs, unchanged: ``trainer/asilfd.py:a_silfd_trainer`` with its shipped
``configs/mujoco/hopper.yaml`` (only ``num_steps`` set to ``--steps``), as their ``run.py``
calls it (``np.random.seed``, ``torch.manual_seed``, ``env.seed``), on CPU with 1 torch
thread. Three things around it are ours, each the thinnest stand-in for what it replaces:

- ``gym``: an old-gym adapter over ``gymnasium.make("Hopper-v5")`` — ``seed`` applies at the
  next reset, ``reset`` returns the observation, ``step`` returns ``done = terminated or
  truncated`` (old gym's TimeLimit), as the reference runs' adapter did;
- the demonstrations: their ``DemonstrateDataset`` unpickles ``demonstrates/opolo_expert/
  hopper-v2.pkl``; we never unpickle, so it reads the same transitions from the paper's
  ``opolo_expert`` npz with this harness's reader (no pickle): the 11 observation columns
  (the time feature dropped), 4000 transitions, ``done`` = 1 at each episode's last step
  — what their pickle holds (docs/algorithms.md, the audit);
- their ``evaluate`` is wrapped to append (step, mean return) to ``--out``.partial as it goes;
  the file takes its name when the run has finished, so an unfinished run is never pooled.

No tensorboard writer and no model files (``args.save`` False). The run stops where theirs
would with ``num_steps = --steps``: at the first episode end past it.
"""

from __future__ import annotations

import argparse
import csv
import sys
import types
from pathlib import Path

import gymnasium
import numpy as np
import torch
import yaml


class OldGymEnv:
    """Hopper-v5 behind old gym's API (reset → obs; step → obs, r, done, info; seed)."""

    def __init__(self, env_id: str):
        self.env = gymnasium.make(env_id)
        self.action_space = self.env.action_space
        self.observation_space = self.env.observation_space
        self._seed: int | None = None

    def seed(self, seed: int) -> None:
        self._seed = seed

    def reset(self) -> np.ndarray:
        obs, _ = self.env.reset(seed=self._seed)
        self._seed = None  # later resets continue the generator, as old gym's did
        return obs

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated or truncated, info


class PaperExpertDemos:
    """The fields their ``DemonstrateDataset`` gives ``a_silfd_trainer``, from the npz."""

    def __init__(self, file_path: str, device: str = "cpu"):
        from harness.demos.loading import read_arrays

        arrays = read_arrays(Path(file_path))
        n = len(arrays["obs"])
        self.expert_states = arrays["obs"][:, :-1].astype(np.float64)
        self.expert_next_states = arrays["next_obs"][:, :-1].astype(np.float64)
        self.expert_actions = arrays["actions"].astype(np.float64)
        self.expert_rewards = arrays["rewards"].reshape(n).astype(np.float64)
        time_feature = arrays["obs"][:, -1]
        last = np.r_[time_feature[1:] > time_feature[:-1], True]  # the feature resets at a new episode
        self.expert_dones = last.astype(np.int64)
        assert self.expert_dones.sum() == len(arrays["episode_returns"]), "episode ends"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--authors", type=Path, required=True, help="a checkout of ccclll777/A-SILfD")
    parser.add_argument("--demos", type=Path, help="the paper's opolo_expert Hopper npz (default: in "
                        "$HARNESS_DEMOS_DIR/opolo_expert)")
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--out", type=Path, required=True, help="CSV of (run, seed, step, eval_return)")
    parser.add_argument("--name", help="the run's name in the CSV (default: s<seed>)")
    args = parser.parse_args()
    if args.demos is None:
        from harness.core.errors import HarnessError
        from harness.core.tasks import get_task
        from harness.demos.loading import find_demo_file
        from harness.demos.naming import resolve_demos_dir

        try:
            args.demos = find_demo_file(resolve_demos_dir(None), get_task("Hopper-v5"), "expert")
        except HarnessError as error:
            parser.error(f"{error}: pass --demos, or set HARNESS_DEMOS_DIR to the folder of the paper's demo sets")
    name = args.name or f"s{args.seed}"

    sys.modules["gym"] = types.SimpleNamespace(make=OldGymEnv)  # their `import gym`
    sys.path.insert(0, str(args.authors))
    import trainer.asilfd as theirs

    configs = yaml.safe_load((args.authors / "configs" / "mujoco" / "hopper.yaml").read_text())
    configs["env"]["env_name"] = "Hopper-v5"
    configs["env"]["demonstrate_path"] = str(args.demos)
    configs["misc"]["num_steps"] = args.steps
    configs = argparse.Namespace(**configs)

    args.out.parent.mkdir(parents=True, exist_ok=True)
    partial = args.out.with_name(args.out.name + ".partial")  # renamed once the run has finished
    out = partial.open("w", newline="")
    writer = csv.writer(out)
    writer.writerow(["run", "seed", "step", "eval_return"])
    evaluate = theirs.evaluate

    def recorded_evaluate(env, agent, episodes, max_steps, total_steps=0, writer_=None):
        mean_return, mean_length = evaluate(env, agent, episodes, max_steps, total_steps, writer_)
        writer.writerow([name, args.seed, total_steps, f"{mean_return:.4f}"])
        out.flush()
        return mean_return, mean_length

    theirs.evaluate = recorded_evaluate
    theirs.DemonstrateDataset = PaperExpertDemos

    torch.set_num_threads(1)
    train_envs, eval_envs = OldGymEnv("Hopper-v5"), OldGymEnv("Hopper-v5")
    space = train_envs.action_space
    run_args = argparse.Namespace(
        state_dim=train_envs.observation_space.shape[0], action_dim=space.shape[0],
        max_action=space.high[0], min_action=space.low[0], action_space=space, device="cpu",
        writer=None, render=False, save=False, train=True, model_path=None, seed=args.seed)
    np.random.seed(args.seed)  # as their run.py
    torch.manual_seed(args.seed)
    train_envs.seed(args.seed)
    eval_envs.seed(args.seed)
    theirs.a_silfd_trainer(run_args, configs, train_envs, eval_envs)
    out.close()
    partial.replace(args.out)


if __name__ == "__main__":
    main()

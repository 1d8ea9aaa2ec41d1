# The authors' defaults of A-SILfD (their public code's configuration) on HalfCheetah-v5 and Ant-v5,
# the paper's 4 expert trajectories, seeds 10, 20, 30, 200k online steps (past Table 1's 120k and
# 180k for these tasks), 10 deterministic evaluation episodes every 2000 steps (the authors' code's
# protocol): the default's first numbers on these tasks, beside the paper-text runs at the same
# steps (table1_paper_text.yaml). Run in chunks of whole trials; committed under
# evidence/defaults_cheetah_ant/.
description: "A-SILfD at the authors' defaults, HalfCheetah-v5 and Ant-v5, 200k steps, expert demos"
algorithms: [asilfd]
tasks: [HalfCheetah-v5, Ant-v5]
demos: [expert]
seeds: [10, 20, 30]
budget: defaults
budgets:
  defaults: {steps: 200000, eval_every: 2000, eval_episodes: 10, checkpoint_every: 10000,
             note: "200k steps at the authors' evaluation protocol"}
resources: {cpu: 1, gpu: 0}
precision: fp32   # as table1_paper_text.yaml: one precision on every CPU the trials run on

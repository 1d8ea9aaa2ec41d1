# Reproduction evidence (RESULTS.md): A-SILfD and the REDQ baselines on Hopper-v5 and
# Walker2d-v5 with the paper's 4 expert trajectories, 100k online steps, evaluated as the authors'
# code does (10 episodes every 2000 steps; the paper states no cadence). REDQ uses no
# demonstrations (demos: none).
# Run in chunks of whole trials (`--only`), each finished trial committed under evidence/fidelity/.
description: "Fidelity: A-SILfD, REDQ, REDQ-LfD, REDQ-BC at 100k steps, expert demos"
algorithms: [asilfd, redq, redq_lfd, redq_bc]
tasks: [Hopper-v5, Walker2d-v5]
demos: [expert]
seeds: [10, 20, 30]
budget: fidelity
budgets:
  fidelity: {steps: 100000, eval_every: 2000, eval_episodes: 10, checkpoint_every: 10000,
             note: "a fifth of the paper's budget, evaluated as the authors' code does"}
resources: {cpu: 1, gpu: 0}
precision: bf16   # the fastest setting that passed its learning check (BENCHMARKS.md), pinned: evidence from any machine

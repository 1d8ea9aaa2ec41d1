# The paper-text configuration of A-SILfD (one hidden layer of 256, raw λ term, best-K
# eviction of B_e, no random start steps, no policy delay, linear λ) beside the authors'
# defaults (fidelity.yaml), Hopper-v5, expert demos, 60k steps, evaluated as the authors' code does
# (10 episodes every 2000 steps; the paper states no cadence).
description: "A-SILfD as the paper's text describes it, Hopper-v5, 60k steps"
algorithms: [asilfd]
tasks: [Hopper-v5]
demos: [expert]
seeds: [10, 20, 30]
variants:
  - name: paper_text
    params: {hidden: [256], policy_loss: raw, be_policy: best_k, start_steps: 0, policy_delay: 1,
             lambda_schedule: linear}
budget: fidelity
budgets:
  fidelity: {steps: 60000, eval_every: 2000, eval_episodes: 10, checkpoint_every: 10000,
             note: "60k steps, evaluated as the authors' code does"}
resources: {cpu: 1, gpu: 0}
precision: bf16   # the fastest setting that passed its learning check (BENCHMARKS.md), pinned: evidence from any machine

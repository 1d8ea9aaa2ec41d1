# Table 1's A-SILfD column at the paper's budget, in the configuration the paper's text describes
# (one hidden layer of 256, raw λ term, best-K eviction of B_e, no random start steps, no policy
# delay, linear λ): four tasks, the paper's 4 expert trajectories, seeds 10, 20, 30, 500k online
# steps, 10 deterministic evaluation episodes every 2000 steps (the authors' code's protocol; the
# paper states no evaluation cadence). Run in chunks of whole trials (`--only`), Hopper-v5 and
# Walker2d-v5 first; each finished trial is committed under evidence/table1_paper_text/.
description: "Table 1, A-SILfD as the paper's text describes it, 500k steps, expert demos"
algorithms: [asilfd]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert]
seeds: [10, 20, 30]
variants:
  - name: paper_text
    params: {hidden: [256], policy_loss: raw, be_policy: best_k, start_steps: 0, policy_delay: 1,
             lambda_schedule: linear}
budget: table1
budgets:
  table1: {steps: 500000, eval_every: 2000, eval_episodes: 10, checkpoint_every: 10000,
           note: "the paper's 500k steps at the authors' evaluation protocol"}
resources: {cpu: 1, gpu: 0}
# float32 on every CPU: for this network it is the faster precision on an Intel Xeon with AMX
# (238 against 145 env steps/s) and, since its backward is in closed form, on an AMD EPYC Zen 5
# (367 against 310, two trials at once), the only one an AVX2-only CPU runs at speed, and one
# precision for every trial keeps the seeds comparable (bf16 was 1.7x faster on AMD Zen 4 with the
# plain layers; BENCHMARKS.md).
precision: fp32

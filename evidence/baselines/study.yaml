kind: methods
title: Every method of Figure 4 on Hopper-v5 (expert demos, 30k steps, float32)
question: Is A-SILfD above every other method of the paper's Figure 4 early in training, as the paper has it?
order: 30
runs:
  - from: baselines
    where: {task: Hopper-v5, demos: expert, precision: fp32, compiled: false, budget: 30000}
beside:
  from: check
  where: {task: Hopper-v5, algo: asilfd, precision: fp32, compiled: false, hidden: 256×256, seed: [10, 20, 30]}
  method: asilfd
task: Hopper-v5
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before
text: >-
  Each method at its defaults: `harness run --algo METHOD --task Hopper-v5 --demos expert --steps 30000
  --threads 1 --precision fp32` (a variant adds its `--set`), the seeds listed per row (10, 20, 30 asked; the
  rest had not finished); A-SILfD: the float32 runs above, seeds 10, 20, 30. A method's offline phase (AWAC's
  and IQL's pre-training, the *_lfd demo-replay and the BC pre-training) is not counted in the steps.

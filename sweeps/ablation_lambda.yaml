# The λ schedule of the policy constraint: the authors' step decay (λ₀ 1, −0.02 every 1000
# steps, floor λ_min per task), the same span as linear, exponential and cosine decays over
# 200k steps (lambda_horizon), and λ held at λ₀ = 1. A tuned schedule of `harness tune lambda`
# is one more variant: {name: tuned, params: {lambda: tuned}} (needs tuned/lambda_<task>.yaml).
description: "λ schedules of A-SILfD's policy constraint"
algorithms: [asilfd]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert]
seeds: [10, 20, 30]
variants:
  lambda_schedule: [step, linear, exponential, cosine, constant]
budget: paper
resources: {cpu: 1, gpu: 0}

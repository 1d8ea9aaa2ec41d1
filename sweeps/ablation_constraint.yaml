# Figure 5 of the paper: A-SILfD with and without the policy constraint (constraint: false
# gives λ ≡ 0; B_e and the ratio batch stay).
description: "Figure 5: with and without the policy constraint"
algorithms: [asilfd]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert]
seeds: [10, 20, 30]
variants:
  constraint: [true, false]
budget: paper
resources: {cpu: 1, gpu: 0}

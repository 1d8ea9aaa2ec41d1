# Figure 6 of the paper: the share α of each mini-batch drawn from B_e (0: no B_e samples).
description: "Figure 6: ratio α of B_e transitions in each batch"
algorithms: [asilfd]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert]
seeds: [10, 20, 30]
variants:
  ratio: [0, 0.25, 0.5, 0.75]
budget: paper
resources: {cpu: 1, gpu: 0}

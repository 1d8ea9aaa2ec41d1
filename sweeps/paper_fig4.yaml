# Figure 4 of the paper: demonstrations of decreasing quality (expert, mixed = 2 expert + 2
# imperfect, imperfect) on the four tasks, A-SILfD and the baselines the harness has
# (AWAC and IQL of the paper's figure are not implemented yet).
description: "Figure 4: expert, mixed and imperfect demonstrations"
algorithms: [asilfd, redq, redq_bc, redq_lfd, td3_bc, dac, opolo, sail]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert, mixed, imperfect]
seeds: [10, 20, 30]
budget: paper
resources: {cpu: 1, gpu: 0}

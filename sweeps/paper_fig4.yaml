# Figure 4 of the paper: demonstrations of decreasing quality (expert, mixed = 2 expert + 2
# imperfect, imperfect) on the four tasks, A-SILfD and the baselines the harness has
# (the offline-to-online AWAC and IQL of the figure included; its imitation methods DAC,
# OPOLO and SAIL are not implemented yet). The x-axis is online steps: AWAC's and IQL's
# offline updates (pretrain_steps, the LfD baselines' per-task budget) are logged apart.
description: "Figure 4: expert, mixed and imperfect demonstrations"
algorithms: [asilfd, redq, redq_bc, redq_lfd, td3_bc, awac, iql]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert, mixed, imperfect]
seeds: [10, 20, 30]
budget: paper
resources: {cpu: 1, gpu: 0}

# Figure 4 of the paper: demonstrations of decreasing quality (expert, mixed = 2 expert + 2
# imperfect, imperfect) on the four tasks, A-SILfD and the baselines the harness has
# (all of the figure's methods: the offline-to-online AWAC and IQL, the imitation methods DAC,
# OPOLO and SAIL). The x-axis is online steps: AWAC's and IQL's offline updates
# (pretrain_steps, the LfD baselines' per-task budget) are logged apart.
description: "Figure 4: expert, mixed and imperfect demonstrations"
algorithms: [asilfd, redq, redq_bc, redq_lfd, td3_bc, awac, iql, dac, opolo, sail]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert, mixed, imperfect]
seeds: [10, 20, 30]
budget: paper
resources: {cpu: 1, gpu: 0}

# Table 1 of the paper: A-SILfD against the REDQ baselines, 4 expert trajectories, 500k steps.
# REDQ uses no demonstrations, so it runs once per task and seed (demos: none).
description: "Table 1: A-SILfD, REDQ, REDQ-BC and REDQ-LfD with 4 expert trajectories"
algorithms: [asilfd, redq, redq_bc, redq_lfd]
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
demos: [expert]
seeds: [10, 20, 30]
budget: paper
resources: {cpu: 1, gpu: 0}

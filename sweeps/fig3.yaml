# Figure 3 of the paper: how TD3 uses a few demonstrations on Walker2d: from scratch, with a
# behaviour-cloned initial policy (td3_bc_init), and with the demos in its replay buffer
# after offline pre-training on them (td3_lfd).
description: "Figure 3: TD3, TD3 with BC initialisation, TD3-LfD on Walker2d"
algorithms: [td3, td3_bc_init, td3_lfd]
tasks: [Walker2d-v5]
demos: [expert]
seeds: [10, 20, 30]
budget: paper
resources: {cpu: 1, gpu: 0}

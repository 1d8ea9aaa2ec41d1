kind: precision
title: bf16 against fp32 (our A-SILfD, expert demos, seeds 10, 20, 30, 30k steps)
question: Does A-SILfD learn as well with its updates in bfloat16 as in float32?
order: 20
listed_in_header: true
runs:
  - from: check
    where: {algo: asilfd, hidden: 256×256, seed: [10, 20, 30]}
tasks: [Hopper-v5, Walker2d-v5]
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before

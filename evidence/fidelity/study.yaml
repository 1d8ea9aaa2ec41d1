kind: sweep
title: "Fidelity sweep: A-SILfD and the REDQ family at 100k steps (`sweeps/fidelity.yaml`)"
question: >-
  Do A-SILfD and the REDQ family, at the authors' defaults, surpass the basic reward when Table 1 says, and in
  the paper's order?
order: 40
name: fidelity sweep
tasks: [Hopper-v5, Walker2d-v5]
ranking: [asilfd, redq_lfd, redq_bc, redq]
thresholds: [1000, 2000, 3000]
checkpoints: [50000, 100000]
curve_every: 10000
text: >-
  Hopper-v5 and Walker2d-v5, expert demos, seeds 10, 20, 30, 10 evaluation episodes every 2000 steps (the
  authors' code's cadence; the paper states none); run in chunks of whole trials and committed trial by trial
  (`evidence/README.md`).
when_empty: No trial of the fidelity sweep has been committed yet.

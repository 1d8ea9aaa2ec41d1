kind: sweep_windows
title: "Table 1's paper-text A-SILfD on Hopper-v5 again, with the critics' closed-form backward (`sweeps/table1_paper_text.yaml`)"
question: >-
  Does A-SILfD in the paper-text configuration learn as it did once the one-hidden-layer critic ensemble's
  backward is computed in closed form (the same gradients to float32 rounding, 1.55x the env steps/s), over
  the paper's 500k steps?
order: 62
name: closed form
claim: The closed-form backward against the plain layers
against:
  from: table1_paper_text
  where: {algo: asilfd}
  method: plain layers
tasks: [Hopper-v5]
window_size: 100000
windows_fixed: after
windows_note: the 100k windows were chosen while the first two trials ran (near 150k steps), from their progress lines, before any window was computed; seed 30 started after
surpass: true
text: >-
  Trials of `sweeps/table1_paper_text.yaml` on Hopper-v5 (expert demos, 10 evaluation episodes every 2000
  steps, float32) run again from step 0 with the closed-form backward of the critic ensemble
  (`algorithms/networks.py`, `OneHiddenLayer`), beside the trials of the section above, which ran the plain
  layers. Same configs and seeds: the runs differ only by float32 rounding, which training amplifies, so
  each pair is two draws of the same learner, not the same curve. Finished trials only, each cut after its
  evaluation scheduled at {horizon}. Mean evaluation return per run over windows of 100k steps (chosen while
  the first two of these trials ran), each evaluation in the window of the grid step that scheduled it (the
  last window includes its end), then Table 1's surpass step of the seed-mean curve and of each run's own.
  The summary's rank test is one-sided, closed form > plain layers, as in every comparison of this kind; a
  closed form that learned worse would show in the table as its runs below the plain layers' in window after
  window. With 3 runs a side neither direction can be shown at p ≤ 0.05 two-sided (the lowest possible is
  0.10): the section shows whether the two sets of runs overlap, not that they are equal.
when_empty: No finished trial of `evidence/table1_closed_form/` yet (`harness sweep table1_paper_text`).

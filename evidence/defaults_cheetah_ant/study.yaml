kind: sweep_windows
title: "The authors' defaults of A-SILfD on HalfCheetah-v5 and Ant-v5 (`sweeps/defaults_cheetah_ant.yaml`)"
question: >-
  How does A-SILfD at the authors' public defaults learn on HalfCheetah-v5 and Ant-v5, past Table 1's steps for
  them (120k, 180k), beside the paper-text configuration at the same steps?
order: 65
name: default
claim: The authors' defaults against the paper-text configuration
against:
  from: table1_paper_text
  where: {algo: asilfd}
  method: paper text
tasks: [HalfCheetah-v5, Ant-v5]
window_size: 40000
windows_fixed: before
surpass: true
text: >-
  A-SILfD at the authors' defaults, expert demos, 10 evaluation episodes every 2000 steps, float32, beside the
  paper-text trials of Table 1's A-SILfD column (the section above), each cut after its evaluation scheduled at
  {horizon}. Finished trials only. Mean evaluation return per run over windows of 40k steps (fixed before any of
  these runs), each evaluation in the window of the grid step that scheduled it (the last window includes its
  end), then Table 1's surpass step (the rule of the section above) of the seed-mean curve and of each run's own
  over those evaluations: a curve that ends at {horizon} just above the line is credited from its last dip,
  however short the hold, so a step near {horizon} says little.
when_empty: No finished trial of `evidence/defaults_cheetah_ant/` yet (`harness sweep defaults_cheetah_ant`).

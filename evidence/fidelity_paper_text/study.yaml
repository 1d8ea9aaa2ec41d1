kind: sweep_windows
title: The paper-text configuration of A-SILfD (`sweeps/fidelity_paper_text.yaml`)
question: >-
  Does A-SILfD as the paper's text describes it (one hidden layer of 256) learn differently from the
  authors' public defaults on Hopper-v5?
order: 50
name: paper text
claim: The paper-text configuration against the default
against:
  from: fidelity
  where: {method: asilfd}
  method: default
tasks: [Hopper-v5]
window_size: 20000
windows_fixed: after
windows_note: the last was the one first reported
text: >-
  Mean evaluation return per run over windows of the first {horizon} steps (the paper-text trials' budget):
when_empty: No finished trial of `evidence/fidelity_paper_text/` yet.

kind: authors_code
title: Our A-SILfD against the authors' code (Hopper-v5, expert demos)
question: >-
  Does our A-SILfD, at the authors' defaults, learn as fast as the paper authors' own code on the same task,
  demonstrations and evaluation?
order: 10
ours:
  from: check
  where: {task: Hopper-v5, algo: asilfd, precision: fp32, compiled: false, hidden: 256×256}
theirs:
  - from: reference
    described: the runs of `evidence/reference/` (provenance there)
  - from: authors_runs
    described: "{n} made with `evidence/authors_runs/run.py` ({runs}: `evidence/authors_runs/`, provenance there)"
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before
windows_note: the reference README's windows; the second ends at 31.1k to hold the authors' last evaluations
text: >-
  Ours: `harness run --algo asilfd --task Hopper-v5 --demos expert --steps 30000 --threads 1 --precision fp32`
  (defaults otherwise), seeds {seeds}. Theirs: {theirs}. Each run's mean evaluation return over a window of
  steps (the windows of the reference's README, fixed before these comparisons):
notes: >-
  What the gap is not: the update rule or the data it is served. On the same weights, batches and random draws
  our update and the authors' agree to float32 rounding (`evidence/authors_update/`, checked by
  `tests/test_authors_update.py`), and the buffers serve exactly what the environment and the demo file gave
  (docs/algorithms.md, "The same batch through both updates"). What still differs is listed there: time-limit
  truncation (theirs terminal), sampling with replacement, the four 1000-step demo ends, the random streams, and
  their trajectory-buffer bug (below). On their side there are only {their_runs} runs, of {their_seeds} seeds.

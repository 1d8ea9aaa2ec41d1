kind: switch
title: bf16 after the weight-cache fix
question: Did the fix of autocast's weight cache change what the bf16 runs learn?
order: 21
level: 3
optional: true
against:
  from: check
  where: {precision: bf16, algo: asilfd}
name: fixed
baseline: before
by_task: true
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before
text: >-
  The bf16 runs above ran with autocast's weight cache on (BENCHMARKS.md, 2026-12-15), which served stale
  weights to a network used with gradients twice in one update context (pre-training, `utd` > 1). The same
  command after the fix (`evidence/bf16_cache_fix/`), paired with the run before it:

kind: precision
title: "Superseded: bf16 with the output layers in bf16 too"
question: How did bf16 learn before the networks' output layers were kept in float32?
order: 22
level: 3
optional: true
runs:
  - from: superseded/bf16_output_layers
    where: {algo: asilfd, hidden: 256×256, seed: [10, 20, 30]}
  - from: check
    where: {precision: fp32, algo: asilfd, hidden: 256×256, seed: [10, 20, 30]}
tasks: [Hopper-v5, Walker2d-v5]
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before
text: >-
  The first bf16 check (`evidence/superseded/bf16_output_layers/`) ran before the networks' output layers were
  kept in float32 (`algorithms.networks.OutputLinear`), against the same float32 runs:

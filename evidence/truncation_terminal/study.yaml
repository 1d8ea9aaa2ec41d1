kind: switch
title: Time-limit truncation as terminal, seed by seed
question: >-
  Does storing the step at which the time limit cuts an episode as terminal, as the authors' gym-0.18 code
  does, change how our A-SILfD learns?
order: 12
level: 3
runs:
  - from: truncation_terminal
    where: {task: Hopper-v5, algo: asilfd, precision: fp32, compiled: false, hidden: 256×256}
against:
  from: check
  where: {task: Hopper-v5, algo: asilfd, precision: fp32, compiled: false, hidden: 256×256}
name: terminal
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before
text: >-
  The authors' code (gym 0.18) marks the step at which the 1000-step time limit cuts an episode as terminal, so
  its critics do not bootstrap there; ours bootstraps through truncation (`truncation_terminal: true`
  reproduces theirs). It acts only from the first training episode that reaches the limit. Same command with
  `--set truncation_terminal=true` (`evidence/truncation_terminal/`):

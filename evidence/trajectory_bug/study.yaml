kind: switch
title: The authors' trajectory-buffer bug, seed by seed
question: >-
  Does the authors' bug, which moves every earlier online transition into B_e at its first admission, change
  how our A-SILfD learns?
order: 11
level: 3
runs:
  - from: trajectory_bug
    where: {task: Hopper-v5, algo: asilfd, precision: fp32, compiled: false, hidden: 256×256}
against:
  from: check
  where: {task: Hopper-v5, algo: asilfd, precision: fp32, compiled: false, hidden: 256×256}
name: bug
columns: [first_admission, experience_buffer_sizes]
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before
text: >-
  Their code clears the episode buffer only when an episode is admitted into B_e, so the first admission also
  moves every earlier online transition (random start-step actions included) into B_e; ours admits the episode
  alone (`authors_trajectory_bug: true` reproduces theirs). {admissions} Same command with
  `--set authors_trajectory_bug=true` (`evidence/trajectory_bug/`):

kind: reruns
title: Fidelity trials rerun in another precision
question: Is a fidelity trial's failure the method's or its precision's?
order: 41
level: 3
of: fidelity
text: >-
  The trial's own `config.yaml` with another `--precision`, same seed (`{folder}/`), under its trial;
  normalised return as above, "average" over all its evaluations (the AUC).

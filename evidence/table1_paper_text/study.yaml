kind: table1
title: "Table 1's A-SILfD column at 500k steps, the paper-text configuration (`sweeps/table1_paper_text.yaml`)"
question: >-
  Does A-SILfD as the paper's text describes it surpass each task's basic reward when Table 1 says, and reach
  Table 1's evaluated performance at the paper's 500k steps?
order: 60
name: paper text
method: asilfd
tasks: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
seeds: [10, 20, 30]
final_steps: 100000
text: >-
  The paper's text's A-SILfD (one hidden layer of 256, raw λ term, best-K eviction of B_e, no random start
  steps, no policy delay, linear λ), expert demos, 500k online steps, 10 evaluation episodes every 2000 steps
  (the authors' code's cadence; the paper states none), float32; run in chunks of whole trials and committed
  trial by trial (`evidence/README.md`). Finished trials only: a seed that has not finished is named in the
  last column with where it stands, and counts in no number. Surpass step (`reports.table1`, Table 1's rule):
  the first evaluation step from which the trailing mean of 5 evaluations stays strictly above the basic
  reward to the end, "No" if it ends at or below it; of the seed-mean curve, then of each seed's own.
  Evaluated performance: the seed-mean return at the last evaluation every finished seed reached ÷ the basic
  reward, then each seed's last evaluation ÷ the basic reward (the two agree when every seed ended at the
  budget); its interval is the 95% Student-t interval of the seeds' own values (n − 1 degrees of freedom, so
  wide with 3 seeds). The surpass rule is censored at the end of the run: a curve that ends just above the line
  surpasses it from its last dip, however short the hold. So the next column says whether each curve
  settled above the line or at it: the share of each seed's evaluations in its last 100k steps that are
  above the basic reward, and the mean of the seeds (100k was chosen after the first trial was seen).

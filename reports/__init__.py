"""Results files → pandas → figures, tables and one PDF (``harness report``).

Works from the files of ``docs/results.md`` alone, so a sweep copied off a cluster can be
reported on a laptop: nothing here imports torch, Ray or MLflow. What the report contains and
how its numbers are computed: ``docs/reports.md``.

    load.py     a sweep directory → ``SweepResults`` (trials table, tidy evaluations)
    table1.py   seed-mean curves, the smoothing rule, the surpass step, Table 1 and the paper's values
    stats.py    IQM / mean with stratified-bootstrap CIs, probability of improvement
    figures.py  learning curves (Figure 4), ablations (Figures 5, 6), statistics plots
    pdf.py      the pages, the PDF, and every figure / table written beside it
"""

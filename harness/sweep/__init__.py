"""Sweeps: named grids of trials run on Ray Tune (``harness sweep``), ``docs/sweeps.md``.

``budgets`` (run length, evaluation cadence, scaling), ``schema`` (the sweep file), ``grid``
(the trials and their ids), ``worker`` (one trial in a Ray worker), ``progress`` (the live
table), ``tracking`` (MLflow), ``driver`` (a launch, resume, ``sweep.json``), ``cli``. Nothing
is imported here, so reading a sweep file never loads Ray.
"""

"""Optuna studies of A-SILfD's parameters (``study``) and the ``tuned:`` files they write (``tuned``)."""

"""The ground every part of the harness stands on: errors, files and locks, value checks, the task
table, the run-directory format and provenance. Torch-free."""

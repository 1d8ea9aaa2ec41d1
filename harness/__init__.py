"""Everything that runs, stores and schedules experiments."""

"""Running one trial: its configuration, the method registry, environments, the trainer, the device
and the speed probes."""

"""The error of sweep files and sweep options."""

from __future__ import annotations

from harness.core.errors import ConfigError


class SweepError(ConfigError):
    """A sweep file or a sweep option that cannot be used; the message names file and key."""

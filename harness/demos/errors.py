"""The errors of demonstration files and sets."""

from __future__ import annotations

from pathlib import Path

from harness.core.errors import HarnessError
from harness.core.tasks import TaskSpec


class DemoError(HarnessError):
    """A demonstration file or set that cannot be used; the message names it."""


class MissingDemos(DemoError):
    """A demo set whose file is not in the demos directory (it may be fetched)."""

    def __init__(self, message: str, quality: str, task: TaskSpec, demos_dir: Path):
        super().__init__(message)
        self.quality, self.task, self.demos_dir = quality, task, demos_dir


class FetchError(HarnessError):
    """A download that failed; nothing was written."""

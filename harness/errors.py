"""The harness's user-facing errors and the did-you-mean hint of their messages (torch-free)."""

from __future__ import annotations

import difflib


class HarnessError(Exception):
    """A user-facing error: printed as one line by the CLI, never with a traceback."""


class ConfigError(HarnessError):
    """A configuration value, file or override that cannot be used; the message names it."""


def suggest(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """`` Did you mean 'x'? Valid: a, b, c.`` for an error message about ``name``."""
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.5)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    return f"{hint} Valid: {', '.join(valid)}."

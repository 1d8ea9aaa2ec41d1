"""The harness's user-facing errors and the did-you-mean hint of their messages (torch-free)."""

from __future__ import annotations

import difflib
import re


class HarnessError(Exception):
    """A user-facing error: printed as one line by the CLI, never with a traceback."""


class ConfigError(HarnessError):
    """A configuration value, file or override that cannot be used; the message names it."""


def did_you_mean(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """`` Did you mean 'x'?`` for the closest valid name, ignoring case and punctuation
    (``A-SILfD`` → ``asilfd``); empty when none is close."""
    def key(s: str) -> str:
        return re.sub(r"[\W_]", "", s.casefold())

    by_key = {key(v): v for v in valid}
    close = difflib.get_close_matches(key(name), list(by_key), n=1, cutoff=0.5)
    return f" Did you mean {by_key[close[0]]!r}?" if close else ""


def suggest(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """`` Did you mean 'x'? Valid: a, b, c.`` for an error message about ``name``."""
    return f"{did_you_mean(name, valid)} Valid: {', '.join(valid)}."

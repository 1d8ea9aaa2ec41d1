"""The harness's user-facing errors and the did-you-mean hint of their messages (torch-free)."""

from __future__ import annotations

import difflib
import math
import re
import reprlib
from typing import Any


class HarnessError(Exception):
    """A user-facing error: printed as one line by the CLI, never with a traceback."""


class ConfigError(HarnessError):
    """A configuration value, file or override that cannot be used; the message names it."""


SHOWN_CHARS = 80
"""the most characters of a value an error message shows"""
MESSAGE_CHARS = 2000
"""the most characters of an error message; a longer one keeps its start and its end"""


class _Brief(reprlib.Repr):
    """A repr that looks at a few items of a few levels only: a YAML alias bomb of a few hundred
    bytes nests 10⁹ shared items, whose full repr takes gigabytes."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel, self.maxstring, self.maxother = 3, SHOWN_CHARS, SHOWN_CHARS
        self.maxlist = self.maxtuple = self.maxdict = self.maxset = self.maxfrozenset = self.maxdeque = 4

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 256:  # Python refuses to print one of more than 4300 digits
            return f"<an integer of about {int(x.bit_length() * math.log10(2)) + 1} digits>"
        return super().repr_int(x, level)


_BRIEF = _Brief()


def shown(value: Any) -> str:
    """``repr(value)`` for an error message: at most ``SHOWN_CHARS`` characters, and cheap
    however large or deep ``value`` is. Every message that quotes a value from a file or an
    option quotes it through here."""
    text = _BRIEF.repr(value)
    return text if len(text) <= SHOWN_CHARS else text[: SHOWN_CHARS - 3] + "..."


def bounded(message: str) -> str:
    """``message`` on one line of printable characters (a terminal escape from a library's message
    or a file name shows as ``?``), at most ``MESSAGE_CHARS`` long (the middle elided)."""
    text = " ".join(message.split()) or "error"
    if len(text) > MESSAGE_CHARS:
        half = (MESSAGE_CHARS - 5) // 2
        text = f"{text[:half]} ... {text[-half:]}"
    return "".join(c if c.isprintable() else "?" for c in text)


def reason(e: BaseException) -> str:
    """What went wrong in ``e``, for the end of a message: its first line, else its type's name
    (some libraries raise with no message at all)."""
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def did_you_mean(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """`` Did you mean 'x'?`` for the closest valid name, ignoring case and punctuation
    (``A-SILfD`` → ``asilfd``); empty when none is close."""
    def key(s: str) -> str:
        return re.sub(r"[\W_]", "", str(s).casefold())

    by_key = {key(v): v for v in valid}
    close = difflib.get_close_matches(key(name), list(by_key), n=1, cutoff=0.5)
    return f" Did you mean {by_key[close[0]]!r}?" if close else ""


def suggest(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """`` Did you mean 'x'? Valid: a, b, c.`` for an error message about ``name``."""
    return f"{did_you_mean(name, valid)} Valid: {', '.join(valid)}."

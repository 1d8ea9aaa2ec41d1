"""Stopping a sweep without losing its trials' work: SIGINT or SIGTERM to the driver.

The driver's handler (``stop_on_signals``) does not stop Ray Tune (which would end the trials'
processes mid-step); it writes ``<sweep dir>/.stop``, holding the signal's number. Every trial
watches for that file (``watch``) and asks its trainer to stop, which saves a checkpoint and
``status.json`` at its next step (``harness.trial.trainer``) and returns, so Tune sees the trial end
and the driver reads every trial's real step back from its run directory; trials not started yet
return at once. The driver then exits 130 (SIGINT) or 143 (SIGTERM) with the resume command. A
second signal stops the driver at once (the trials keep their last checkpoints). The file lives
on the sweep's storage, which every node of a cluster mounts; a launch removes a stale one first.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

STOP_FILE = ".stop"
POLL_SECONDS = 0.5
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def stop_path(sweep_dir: Path | str) -> Path:
    return Path(sweep_dir) / STOP_FILE


def requested(sweep_dir: Path | str) -> int | None:
    """The signal a stop of the sweep was asked with, or None."""
    try:
        text = stop_path(sweep_dir).read_text()
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError:
        return signal.SIGINT
    return int(text) if text.strip().isdigit() else signal.SIGINT


def clear(sweep_dir: Path | str) -> None:
    stop_path(sweep_dir).unlink(missing_ok=True)


class SweepStop:
    """What ``stop_on_signals`` saw: ``signum`` of the first signal (None: none came)."""

    def __init__(self, sweep_dir: Path) -> None:
        self.sweep_dir = Path(sweep_dir)
        self.signum: int | None = None

    def handle(self, signum: int, frame: object) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt  # a second signal: stop now
        self.signum = signum
        # os.write, not print: a handler may run inside another write to stderr
        with contextlib.suppress(OSError):
            fd = os.open(stop_path(self.sweep_dir), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            try:
                os.write(fd, str(signum).encode())
            finally:
                os.close(fd)
        with contextlib.suppress(OSError):
            os.write(sys.stderr.fileno(), f"\n{signal.Signals(signum).name}: stopping; each running trial saves a "
                     "checkpoint at its next step (signal again to stop at once)\n".encode())


@contextlib.contextmanager
def stop_on_signals(sweep_dir: Path) -> Iterator[SweepStop]:
    """SIGINT and SIGTERM ask the sweep's trials to stop (module docstring) while the block
    runs in the main thread; Ray Tune's own SIGINT handler is kept out of the way."""
    stop = SweepStop(sweep_dir)
    clear(sweep_dir)
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    old_env = os.environ.get("TUNE_DISABLE_SIGINT_HANDLER")
    os.environ["TUNE_DISABLE_SIGINT_HANDLER"] = "1"
    for s, handler in previous.items():
        if handler is not signal.SIG_IGN:
            signal.signal(s, stop.handle)
    try:
        yield stop
    finally:
        for s, handler in previous.items():
            if handler is not signal.SIG_IGN:
                signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        if old_env is None:
            os.environ.pop("TUNE_DISABLE_SIGINT_HANDLER", None)
        else:
            os.environ["TUNE_DISABLE_SIGINT_HANDLER"] = old_env
        clear(sweep_dir)


def watch(sweep_dir: Path | str, on_stop: Callable[[int], None]) -> Callable[[], None]:
    """Call ``on_stop(signum)`` (once, from a thread of its own) when the sweep is asked to stop;
    returns the function that ends the watch."""
    done = threading.Event()

    def poll() -> None:
        while not done.wait(POLL_SECONDS):
            signum = requested(sweep_dir)
            if signum is not None:
                on_stop(signum)
                return

    threading.Thread(target=poll, name="sweep-stop-watch", daemon=True).start()
    return done.set

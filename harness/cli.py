"""The ``harness`` command line.

Each subcommand is one module of ``harness/commands/`` exposing ``add_arguments(parser)`` and ``main(args)``;
a module is imported only when its command is named on the command line, so ``harness run``
does not pay for Ray or MLflow at start-up and ``harness report`` never loads torch.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys

from harness.core.errors import HarnessError, bounded

# name → (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("harness.commands.run", "train one algorithm on one task (or resume a stopped run)"),
    "algos": ("harness.commands.algos", "list the algorithms, or every parameter of one (harness algos NAME)"),
    "eval": ("harness.commands.eval", "evaluate a run's policy over K seeded episodes; record a video or watch it"),
    "sweep": ("harness.commands.sweep", "run a named grid of trials on Ray Tune (resume with --resume)"),
    "tune": ("harness.commands.tune", "tune A-SILfD's λ schedule, ratio or both with Optuna, over seeds and tasks"),
    "report": ("harness.commands.report", "build the PDF report of a sweep or of one or more run directories"),
    "demos": ("harness.commands.demos", "fetch, import, list, show, generate and export demonstration sets"),
}


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    """The parser, with the options of the command ``argv`` names (only its module is imported)."""
    parser = argparse.ArgumentParser(
        prog="harness",
        description="Benchmark harness for learning from few, imperfect demonstrations (A-SILfD).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    named = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name != named:
            continue
        importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv).parse_args(argv)
    try:
        return importlib.import_module(COMMANDS[args.command][0]).main(args)
    except HarnessError as e:
        print(f"harness: error: {bounded(str(e))}", file=sys.stderr)
        return 2
    except OSError as e:  # a read-only or full disk, a path that is a file, a size limit
        print(f"harness: error: {os_error(e)}", file=sys.stderr)
        return 2


def os_error(e: OSError) -> str:
    """``PATH: strerror`` of an OS error (both paths of a failed rename)."""
    paths = [str(p) for p in (e.filename, e.filename2) if p is not None]
    reason = e.strerror or type(e).__name__
    if e.errno == errno.EFBIG:
        reason += " (beyond the file-size limit, `ulimit -f`)"
    return bounded(f"{' -> '.join(paths)}: {reason}" if paths else f"{reason} ({e})")


if __name__ == "__main__":
    sys.exit(main())

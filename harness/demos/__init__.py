"""Demonstrations: the paper's files and the harness's own, loaded safely, fetched, stored,
generated and exported. ``docs/demos.md`` is the reference.

The public entry (what the trainer, the sweep and the tests use)::

    load_demos(spec, task, demos_dir)    a set, an .npz file or minari:<id>, never unpickled
    load_demo_file(path, task)           one file, either format
    ensure_demos(spec, task, demos_dir)  load_demos, fetching a missing set of the paper's first
    DemoError, MissingDemos, FetchError  what goes wrong, each message naming the file or set

Inside: ``errors``, ``naming`` (folders, file pattern, set names), ``paper_format``,
``canonical``, ``minari``, ``loading``, ``sources``, ``fetch``, ``store`` and ``generate`` (which
chooses, rolls out and stores; the training run it draws its policies from is
``harness.trial.snapshots``). The command, ``harness demos``, is ``harness.commands.demos``.
"""

from harness.demos.errors import DemoError, FetchError, MissingDemos
from harness.demos.loading import load_demo_file, load_demos
from harness.demos.naming import DEMO_SETS, default_demos_dir
from harness.demos.store import ensure_demos

__all__ = ["DEMO_SETS", "DemoError", "FetchError", "MissingDemos", "default_demos_dir", "ensure_demos",
           "load_demo_file", "load_demos"]

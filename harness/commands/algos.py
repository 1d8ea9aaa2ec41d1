"""``harness algos [NAME]``: the methods, and every parameter of one with its default and meaning.

A parameter's meaning is the docstring written under its field in the config dataclass (the
project's one place for it), read from the source with ``ast``: a subclass's own docstring wins
over the one of the field it redefines.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import textwrap
from typing import Any

from harness.trial.config import to_dict
from harness.trial.registry import ALGORITHMS, get_algo


def field_docs(cls: type) -> dict[str, str]:
    """``{field: one-line docstring}`` for a dataclass and the dataclasses it derives from."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        body = tree.body[0].body  # type: ignore[attr-defined]
        for stmt, following in zip(body, body[1:]):
            if (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)
                    and isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant)
                    and isinstance(following.value.value, str)):
                docs[stmt.target.id] = " ".join(following.value.value.split())
    return docs


def parameter_rows(name: str) -> list[tuple[str, str, str]]:
    """``(parameter, default with per-task defaults, meaning)`` for every field of a method's config."""
    entry = get_algo(name)
    config = entry.cls.Config
    defaults = to_dict(config())
    docs = field_docs(config)
    rows = []
    for f in dataclasses.fields(config):
        default = show(defaults[f.name])
        per_task = {task: values[f.name] for task, values in entry.task_defaults.items() if f.name in values}
        if per_task:
            default += " (" + ", ".join(f"{task}: {show(v)}" for task, v in per_task.items()) + ")"
        rows.append((f.name, default, docs.get(f.name, "")))
    return rows


def show(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", help="a method: list its parameters (default: list the methods)")


def main(args: argparse.Namespace) -> int:
    if args.name is None:
        width = max(map(len, ALGORITHMS))
        for name, entry in ALGORITHMS.items():
            print(f"{name:<{width}}  {entry.description}")
        print("\n`harness algos NAME` lists a method's parameters; set them with `harness run --set KEY=VALUE`.")
        return 0
    entry = get_algo(args.name)
    rows = parameter_rows(args.name)
    print(f"{args.name}: {entry.description}")
    if entry.task_defaults:
        print("(per-task defaults in parentheses replace the default on that task)")
    key_width = max(len(r[0]) for r in rows)
    default_width = max((len(r[1]) for r in rows if len(r[1]) <= 24), default=8)
    for key, default, meaning in rows:
        if len(default) > default_width:  # a long per-task list gets its own line
            print(f"  {key:<{key_width}}  {default}\n  {'':<{key_width}}  {'':<{default_width}}  {meaning}")
        else:
            print(f"  {key:<{key_width}}  {default:<{default_width}}  {meaning}")
    return 0

"""``harness demos``: fetch, import, list, show, generate and export demonstration sets.

    harness demos fetch [--task T ...] [--quality expert|imperfect|authors_mix ...] [--base-url URL]
    harness demos import FILE --task T --quality expert|imperfect [--name NAME] [--replace]
    harness demos list [--task T]
    harness demos show NAME [--task T]
    harness demos generate --task T [--steps N] [--algo td3|redq|...] [--episodes 4]
    harness demos export-minari NAME --task T --dataset-id ID

Every command takes ``--demos-dir`` (default ``$HARNESS_DEMOS_DIR``, else the user cache
directory). ``docs/demos.md`` describes the formats and how ``generate`` chooses its snapshots.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.core.errors import HarnessError, did_you_mean
from harness.core.tasks import TASKS, get_task
from harness.demos.errors import DemoError, FetchError
from harness.demos.fetch import fetch_sources
from harness.demos.generate import generate_demos
from harness.demos.loading import load_demos
from harness.demos.minari import export_minari
from harness.demos.naming import FOLDERS, PAPER_QUALITIES, resolve_demos_dir
from harness.demos.sources import resolve_base_url, select_sources
from harness.demos.store import ensure_demos, fetch_fix_hint, import_demos, inventory
from harness.trial.config import parse_overrides
from harness.trial.snapshots import SnapshotRun


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="demos_command", required=True, metavar="ACTION")
    tasks = ", ".join(TASKS)

    def command(name: str, help_text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--demos-dir", type=Path,
                       help="directory of demo sets (default $HARNESS_DEMOS_DIR, else the user cache)")
        return p

    p = command("fetch", "download the paper's demonstration files and verify their SHA-256")
    p.add_argument("--task", action="append", help=f"only this task, repeatable ({tasks}; default all)")
    p.add_argument("--quality", action="append", choices=tuple(FOLDERS),
                   help="only this set, repeatable (default expert and imperfect; authors_mix: the "
                        "paper authors' own mixed files)")
    p.add_argument("--base-url", help="mirror with the upstream paths (default $HARNESS_DEMOS_URL, else "
                                      "https://raw.githubusercontent.com)")

    p = command("import", "validate a demo file and store it as a demo set")
    p.add_argument("file", type=Path, help=".npz file in the paper's layout or the harness's canonical one")
    p.add_argument("--task", required=True, help=f"task the file is for ({tasks})")
    p.add_argument("--quality", required=True, choices=PAPER_QUALITIES)
    p.add_argument("--name", help="demo set name for --demos (default: the quality)")
    p.add_argument("--replace", action="store_true", help="replace the set's file for this task if there is one")

    p = command("list", "the stored demo sets: trajectories, lengths, returns, terminals")
    p.add_argument("--task", help="only this task")

    p = command("show", "one demo set trajectory by trajectory")
    p.add_argument("name", help="set name (expert, imperfect, mixed, an imported name), minari:<id> or an .npz path")
    p.add_argument("--task", help="only this task (needed for minari: and paths)")

    p = command("generate", "train an expert with our own algorithm and roll out an expert and an imperfect set")
    p.add_argument("--task", required=True, help=f"task ({tasks})")
    p.add_argument("--algo", default="td3", help="algorithm to train (any of `harness algos`; default td3)")
    p.add_argument("--steps", type=int, default=300_000, help="training steps (default 300000)")
    p.add_argument("--seed", type=int, default=0, help="seed of training and rollouts (default 0)")
    p.add_argument("--episodes", type=int, default=4, help="trajectories per set (default 4)")
    p.add_argument("--eval-every", type=int, default=5000,
                   help="steps between evaluations, each one a snapshot candidate (default 5000)")
    p.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation (default 5)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="algorithm parameter override, repeatable")
    p.add_argument("--expert-name", default="expert", help="set name of the expert rollouts (default expert)")
    p.add_argument("--imperfect-name", default="imperfect",
                   help="set name of the imperfect rollouts (default imperfect)")
    p.add_argument("--out", type=Path, help="work directory: training run, snapshots, generate.json "
                                            "(default runs/demos-generate_TASK_ALGO_sSEED_TIME)")
    p.add_argument("--replace", action="store_true", help="replace existing sets of those names for the task")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = command("export-minari", "write a demo set as a local Minari dataset (optional extra: minari)")
    p.add_argument("name", help="set name (expert, imperfect, mixed, ...) or an .npz path")
    p.add_argument("--task", required=True, help=f"task ({tasks})")
    p.add_argument("--dataset-id", required=True, help="Minari id, [namespace/]name-v<version>")
    p.add_argument("--description", default="", help="dataset description")
    p.add_argument("--author", help="dataset author")
    p.add_argument("--replace", action="store_true", help="overwrite a local dataset of that id")
    p.add_argument("--no-fetch", action="store_true", help="do not fetch a missing paper set")


def main(args: argparse.Namespace) -> int:
    handlers = {"fetch": main_fetch, "import": main_import, "list": main_list, "show": main_show,
                "generate": main_generate, "export-minari": main_export_minari}
    return handlers[args.demos_command](args)


def _print(message: str) -> None:
    print(message, file=sys.stderr)


def table(headers: list[str], rows: list[list[str]], right: set[int] = frozenset()) -> str:
    widths = [max(len(str(r[i])) for r in [headers, *rows]) for i in range(len(headers))]

    def line(cells: list[str]) -> str:
        return "  ".join(str(c).rjust(w) if i in right else str(c).ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()
    return "\n".join([line(headers), line(["-" * w for w in widths]), *map(line, rows)])


def _demos_dir(args: argparse.Namespace) -> Path:
    return resolve_demos_dir(args.demos_dir)


def _returns(returns) -> str:
    return f"{min(returns):.1f} / {sum(returns) / len(returns):.1f} / {max(returns):.1f}"


# ---------------------------------------------------------------------- fetch, import
def main_fetch(args: argparse.Namespace) -> int:
    families = [get_task(t).family for t in args.task] if args.task else None
    qualities = tuple(args.quality) if args.quality else PAPER_QUALITIES
    demos_dir = _demos_dir(args)
    sources = select_sources(families, qualities)
    print(f"fetching {len(sources)} files from {resolve_base_url(args.base_url)} into {demos_dir}")
    results = []
    for source in sources:
        try:
            results += fetch_sources([source], demos_dir, args.base_url, log=print)
        except FetchError as e:  # the fix hint `harness run` gives for the same failure
            task = next(t for t in TASKS.values() if t.family == source.family)
            quality = source.quality if source.quality in PAPER_QUALITIES else f"expert --name {source.quality}"
            raise FetchError(f"{e}; {fetch_fix_hint(task, quality)}") from None
    counts = {s: sum(r.status == s for r in results) for s in ("downloaded", "replaced", "present", "skipped")}
    print(", ".join(f"{n} {s}" for s, n in counts.items() if n) + " (SHA-256 verified)")
    return 0


def main_import(args: argparse.Namespace) -> int:
    task = get_task(args.task)
    path, demos = import_demos(args.file, task, args.quality, args.name, _demos_dir(args), args.replace)
    name = args.name or args.quality
    print(f"imported {args.file} as {name!r} for {task.env_id}: {demos.num_episodes} trajectories, returns "
          f"{_returns(demos.episode_returns)} -> {path} (use --demos {name})")
    return 0


# ---------------------------------------------------------------------- list, show
def main_list(args: argparse.Namespace) -> int:
    task = get_task(args.task) if args.task else None
    demos_dir = _demos_dir(args)
    entries = inventory(demos_dir, task)
    print(f"demos directory: {demos_dir}")
    if not entries:
        print("no demo sets (get the paper's with `harness demos fetch`, or `harness demos import` / `generate`)")
        return 0
    rows = []
    for e in entries:
        task_id = e.task.env_id if e.task else "?"
        if e.demos is None:
            rows.append([e.name, task_id, e.quality, "-", "-", "-", "-", "-", e.format, f"UNUSABLE: {e.error}"])
            continue
        d = e.demos
        rows.append([e.name, task_id, e.quality, str(d.num_episodes), str(len(d)),
                     f"{d.episode_lengths.min()}-{d.episode_lengths.max()}", _returns(d.episode_returns),
                     str(int(d.terminals.sum())), e.format, e.origin])
    print(table(["set", "task", "quality", "traj", "transitions", "lengths", "return min / mean / max",
                 "terminal", "format", "origin"], rows, right={3, 4, 6, 7}))
    print("mixed (--demos mixed): the first 2 expert + the first 2 imperfect trajectories of a task")
    return 0


def _show(title: str, demos, lines: list[str]) -> None:
    print(title)
    for line in lines:
        print(f"  {line}")
    rows = [[str(k), str(demos.episode_lengths[k]), f"{demos.episode_returns[k]:.1f}",
             "terminal" if demos.terminals[demos.episode_index == k].any() else "truncated",
             str(int((demos.episode_index == k).sum()))]
            for k in range(demos.num_episodes)]
    print("\n".join("  " + line for line in table(
        ["traj", "length", "return", "end", "transitions"], rows, right={0, 1, 2, 4}).splitlines()))
    print(f"  {demos.num_episodes} trajectories, {len(demos)} transitions, return min / mean / max "
          f"{_returns(demos.episode_returns)}, {int(demos.terminals.sum())} terminal")


def main_show(args: argparse.Namespace) -> int:
    demos_dir = _demos_dir(args)
    task = get_task(args.task) if args.task else None
    entries = inventory(demos_dir, task, name=args.name)
    if entries:
        for e in entries:
            lines = [f"file: {e.path}", f"format: {e.format}; origin: {e.origin}; quality: {e.quality}",
                     f"sha256: {e.sha256}"]
            lines += [f"{k}: {v}" for k, v in sorted(e.metadata.items()) if k not in ("quality", "origin")]
            if e.demos is None:
                print(f"{e.name} / {e.task.env_id if e.task else '?'}: UNUSABLE: {e.error}")
                continue
            _show(f"{e.name} / {e.task.env_id}", e.demos, lines)
        return 0
    tasks = [task] if task else list(TASKS.values()) if args.name == "mixed" else []
    if not tasks:
        known = sorted({e.name for e in inventory(demos_dir)} | {"mixed"})
        raise HarnessError(f"no stored demo set {args.name!r} in {demos_dir} (see `harness demos list`); "
                           f"for minari:<id> or a file, give --task.{did_you_mean(args.name, known)}")
    shown = 0
    for t in tasks:
        try:
            demos = load_demos(args.name, t, demos_dir)
        except DemoError:
            if task is not None:
                raise
            continue  # mixed over all tasks: skip those without both sets
        _show(f"{args.name} / {t.env_id}", demos, [f"source: {demos.source}"])
        shown += 1
    if not shown:
        raise HarnessError(f"no task has both an expert and an imperfect set in {demos_dir}")
    return 0


# ---------------------------------------------------------------------- generate, export
def main_generate(args: argparse.Namespace) -> int:
    result = generate_demos(
        get_task(args.task), SnapshotRun, algo=args.algo, steps=args.steps, seed=args.seed, episodes=args.episodes,
        eval_every=args.eval_every, eval_episodes=args.eval_episodes, overrides=parse_overrides(args.set),
        work_dir=args.out, demos_dir=_demos_dir(args), names=(args.expert_name, args.imperfect_name),
        replace=args.replace, threads=args.threads, progress=not args.no_progress,
    )
    for quality, path in result.files.items():
        print(f"{quality}: {path} (returns {_returns(result.returns[quality])})")
    print(f"work directory: {result.work_dir} (snapshots, training run, generate.json)")
    return 0


def main_export_minari(args: argparse.Namespace) -> int:
    task = get_task(args.task)
    demos = ensure_demos(args.name, task, _demos_dir(args), fetch=not args.no_fetch)
    path = export_minari(demos, task, args.dataset_id, description=args.description,
                         algorithm_name=None, author=args.author, replace=args.replace)
    print(f"exported {args.name} / {task.env_id} ({demos.num_episodes} trajectories) as Minari dataset "
          f"{args.dataset_id} at {path} (load with --demos minari:{args.dataset_id})")
    return 0

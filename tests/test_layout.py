"""The package layout: no import cycles among the project's modules, and the reports without torch."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("algorithms", "baselines", "harness", "reports")
# Packages a module may import inside a function: optional or slow to import.
HEAVY = {"ray", "mlflow", "optuna", "minari", "torch", "gymnasium", "mujoco", "yaml", "matplotlib", "pandas",
         "scipy", "imageio", "imageio_ffmpeg"}


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((REPO / pkg).rglob("*.py"))}


def imports(path: Path, modules: dict[str, Path]) -> list[tuple[str, bool]]:
    """(project module imported, whether inside a function) for every import of the file;
    ``if TYPE_CHECKING:`` blocks do not count."""
    tree = ast.parse(path.read_text())
    out: list[tuple[str, bool]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and ast.unparse(child.test) == "TYPE_CHECKING":
                continue
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            names: list[str] = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                # `from pkg import sub` imports the submodule when there is one
                names = [f"{child.module}.{a.name}" if f"{child.module}.{a.name}" in modules else child.module
                         for a in child.names]
            out.extend((n, inner) for n in names if n in modules)
            visit(child, inner)

    visit(tree, False)
    return out


def test_no_import_cycles_even_through_imports_inside_functions():
    modules = project_modules()
    graph = {m: sorted({n for n, _ in imports(p, modules)} - {m}) for m, p in modules.items()}
    state: dict[str, str] = {}
    stack: list[str] = []

    def dfs(m: str) -> None:
        state[m] = "open"
        stack.append(m)
        for n in graph[m]:
            if state.get(n) == "open":
                cycle = [*stack[stack.index(n):], n]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if n not in state:
                dfs(n)
        stack.pop()
        state[m] = "done"

    for m in graph:
        if m not in state:
            dfs(m)


def test_imports_inside_functions_are_of_heavy_or_optional_packages_only():
    """A project module imported inside a function would hide a cycle or a start-up cost; only
    the command modules defer the modules that pull in Ray or torch, and say so."""
    deferred_ok = {  # importer → project modules it may import inside functions
        "harness.commands.run": {"harness.trial.trainer",  # torch
                                 "harness.trial.tracking",  # mlflow
                                 "harness.trial.device"},  # torch, for --dry-run's precision
        "harness.commands.sweep": {"harness.sweep.driver", "harness.sweep.estimate"},  # Ray / torch, when used
        "harness.commands.report": {"reports", "reports.stats", "reports.load", "reports.pdf",  # pandas
                                    "reports.runs"},
        "harness.tune.study": {"harness.trial.trainer", "harness.trial.device",  # torch
                               "harness.sweep.driver"},  # Ray: only with --parallel
    }
    modules = project_modules()
    for m, path in modules.items():
        for n, in_function in imports(path, modules):
            if in_function:
                assert n in deferred_ok.get(m, set()), f"{m} imports {n} inside a function"
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for inner in ast.walk(node):
                    if isinstance(inner, ast.Import):
                        roots = {a.name.split(".")[0] for a in inner.names}
                    elif isinstance(inner, ast.ImportFrom) and inner.level == 0 and inner.module:
                        roots = {inner.module.split(".")[0]}
                    else:
                        continue
                    outside = roots - HEAVY - set(PACKAGES) - {"importlib"}
                    assert not outside, f"{m}: {node.name} imports {sorted(outside)} inside a function"


def test_reports_and_the_shared_modules_import_without_torch():
    code = ("import sys, reports.pdf, reports.figures, reports.stats, reports.table1, reports.load, "
            "harness.core.errors, harness.core.tasks, harness.core.rundir, harness.trial.config, "
            "harness.trial.rundir_config, harness.sweep.budgets; print(sorted(m for m in ('torch', 'gymnasium', "
            "'harness.trial.envs', 'harness.trial.trainer') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def reachable(start: str, modules: dict[str, Path]) -> set[str]:
    """Every project module ``start`` imports, directly or through others, inside functions too."""
    seen, todo = set(), [start]
    while todo:
        for name, _ in imports(modules[todo.pop()], modules):
            if name not in seen:
                seen.add(name)
                todo.append(name)
    return seen


def test_the_boundaries_between_the_parts_hold():
    """Reports read run directories, not the code that trains or the commands; demos do not train;
    the ground every part stands on (``harness.core``) imports none of the parts."""
    modules = project_modules()
    rules = {"reports": ("harness.trial.trainer", "harness.trial.envs", "harness.commands"),
             "harness.demos": ("harness.trial.trainer",),
             "harness.core": ("harness.trial", "harness.commands", "harness.sweep", "harness.tune", "harness.demos")}
    for package, forbidden in rules.items():
        for module in (m for m in modules if m == package or m.startswith(f"{package}.")):
            crossed = sorted(n for n in reachable(module, modules) if n.startswith(forbidden))
            assert not crossed, f"{module} imports {crossed[0]} (through its imports)"

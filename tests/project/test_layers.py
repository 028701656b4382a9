"""fpgym's layers: imports run only downward, and no fpgym module imports itself round a circle (docs/layout.md).

Every module under ``fpgym/`` is read with :mod:`ast` (nothing is imported): each ``import`` and ``from ... import``
— at the top of the module and inside functions alike — and each ``importlib.import_module("fpgym....")`` with a
literal name is an edge of the import graph. :data:`LAYERS` maps every module to its layer; the checks fail
naming the importing module, its line and the imported one. The retired module paths
(:data:`fpgym.retired.RETIRED`) have no module any more: importing one fails naming its new home. A package's
``__init__``, which Python runs before any of its modules, is not counted as an edge of every importer (every
module would otherwise import the root ``fpgym``); what the ``__init__`` itself imports is.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from fpgym.retired import RETIRED

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "fpgym")

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundations", ("fpgym.retired", "fpgym.extras", "fpgym.resources", "fpgym.randomization", "fpgym.validation")),
    ("robots", ("fpgym.robots",)),
    ("controllers", ("fpgym.controllers",)),
    ("tasks", ("fpgym.tasks",)),
    ("plant", ("fpgym.plant",)),
    ("interfaces", ("fpgym.interfaces",)),
    ("env", ("fpgym.env", "fpgym.registration", "fpgym.rendering")),
    (
        "residual spaces",
        (
            "fpgym.residual.defaults",
            "fpgym.residual.space",
            "fpgym.residual.corrector",
            "fpgym.residual.observation",
            "fpgym.residual.reward",
        ),
    ),
    ("experts", ("fpgym.experts", "fpgym")),
    ("policies", ("fpgym.policies",)),
    ("wrappers", ("fpgym.wrappers", "fpgym.residual")),
    ("eval", ("fpgym.eval",)),
    ("learn", ("fpgym.learn",)),
    ("tools", ("fpgym.tools",)),
)
"""The layers, lowest first, each with its modules and packages (a package: every module in it; ``fpgym``: the
root ``__init__`` alone — it registers the ids and hands out the env and the experts). A module may import its own
layer and the layers below it, never one above: robots, controllers and tasks at the bottom (a controller is a
pure function of state and reference; a task never touches MuJoCo), then the plant, the robot interfaces, the env,
the residual's spaces, corrector, observation and reward (the experts offer the spaces), the experts, the policy
registry, the wrappers (with the residual wrapper and :mod:`fpgym.residual`'s ``__init__``, which hands out every
residual name lazily), evaluation, learning and the tools."""


@dataclass(frozen=True)
class Edge:
    """One import: ``source`` (its file's ``line``) imports ``target``; ``lazy``: inside a function."""

    source: str
    target: str
    line: int
    lazy: bool

    def where(self) -> str:
        """``fpgym/x.py:12 (lazy)``."""
        path = self.source.replace(".", "/")
        return f"{path}.py:{self.line}" + (" (inside a function)" if self.lazy else "")


def read_modules(root: str = ROOT) -> dict[str, tuple[str, bool]]:
    """Every module under ``root`` (the ``fpgym`` folder): its dotted name → (its source, whether a package)."""
    modules = {}
    base = os.path.dirname(root)
    for folder, _, files in os.walk(root):
        for file in sorted(files):
            if not file.endswith(".py"):
                continue
            parts = os.path.relpath(os.path.join(folder, file), base)[:-3].split(os.sep)
            package = parts[-1] == "__init__"
            name = ".".join(parts[:-1] if package else parts)
            with open(os.path.join(folder, file), encoding="utf-8") as f:
                modules[name] = (f.read(), package)
    return modules


def _edges_of(name: str, source: str, package: bool, known: set[str]) -> list[Edge]:
    """The fpgym imports of one module."""
    edges: list[Edge] = []

    def add(target: str, node: ast.AST, lazy: bool) -> None:
        if target == "fpgym" or target.startswith("fpgym."):
            edges.append(Edge(name, target, node.lineno, lazy))  # type: ignore[attr-defined]

    def visit(node: ast.AST, lazy: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = lazy or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    add(alias.name, child, lazy)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    parts = name.split(".") if package else name.split(".")[:-1]
                    parts = parts[: len(parts) - (child.level - 1)]
                    base = ".".join(parts + ([base] if base else []))
                for alias in child.names:
                    sub = f"{base}.{alias.name}"
                    add(sub if sub in known else base, child, lazy)
            elif (
                isinstance(child, ast.Call)
                and isinstance(child.func, (ast.Attribute, ast.Name))
                and getattr(child.func, "attr", getattr(child.func, "id", "")) == "import_module"
                and child.args
                and isinstance(child.args[0], ast.Constant)
                and isinstance(child.args[0].value, str)
            ):
                add(child.args[0].value, child, lazy)
            visit(child, inner)

    visit(ast.parse(source), False)
    return list(dict.fromkeys(edges))  # one edge per line and target (``from a import b, c``: one)


def import_graph(modules: dict[str, tuple[str, bool]], exempt: set[str] = frozenset()) -> list[Edge]:
    """Every fpgym import of every module but the ``exempt`` ones."""
    known = set(modules)
    return [
        edge
        for name, (source, package) in sorted(modules.items())
        if name not in exempt
        for edge in _edges_of(name, source, package, known)
    ]


def layer_of(module: str, layers: tuple[tuple[str, tuple[str, ...]], ...] = LAYERS) -> int | None:
    """The index of a module's layer in ``layers`` (the longest matching entry; ``None``: in none)."""
    best, length = None, -1
    for index, (_, entries) in enumerate(layers):
        for entry in entries:
            matches = module == entry or (entry != "fpgym" and module.startswith(entry + "."))
            if matches and len(entry) > length:
                best, length = index, len(entry)
    return best


def upward_imports(edges: list[Edge], layers: tuple[tuple[str, tuple[str, ...]], ...] = LAYERS) -> list[str]:
    """One message per import from a lower layer into a higher one."""
    out = []
    for edge in edges:
        low, high = layer_of(edge.source, layers), layer_of(edge.target, layers)
        if low is not None and high is not None and high > low:
            out.append(
                f"{edge.where()}: {edge.source} ({layers[low][0]}) imports {edge.target} "
                f"({layers[high][0]}), a higher layer"
            )
    return out


def circles(edges: list[Edge]) -> list[str]:
    """One message per import circle (a strongly connected set of modules, or a module importing itself), naming
    the imports that close it."""
    graph: dict[str, list[Edge]] = {}
    for edge in edges:
        graph.setdefault(edge.source, []).append(edge)
        graph.setdefault(edge.target, [])
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def connect(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for edge in graph[v]:
            w = edge.target
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or any(e.target == v for e in graph[v]):
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    out = []
    for component in found:
        inside = [e for e in edges if e.source in component and e.target in component]
        out.append(
            f"import circle {' ↔ '.join(component)}: " + "; ".join(f"{e.where()} imports {e.target}" for e in inside)
        )
    return out


MODULES = read_modules()
EDGES = import_graph(MODULES)


def test_every_module_has_a_layer() -> None:
    unmapped = sorted(m for m in MODULES if layer_of(m) is None)
    assert not unmapped, f"modules in no layer (add them to LAYERS): {unmapped}"


def test_imports_run_only_downward() -> None:
    upward = upward_imports(EDGES)
    assert not upward, "\n".join(upward)


def test_no_import_circle() -> None:
    found = circles(EDGES)
    assert not found, "\n".join(found)


def test_the_checker_flags_an_upward_import_at_the_top_and_inside_a_function() -> None:
    fake = {
        "fpgym.env": ("import numpy\nfrom fpgym.tasks import base\n", False),
        "fpgym.tasks.base": ("", False),
        "fpgym.eval.runner": ("from fpgym.env import ContactEnv\n", False),
        "fpgym.experts": ("def f():\n    from fpgym.eval.runner import rollout\n", False),
        "fpgym.residual.wrapper": ("from fpgym.learn import rl_training\n", False),
        "fpgym.learn.rl_training": ("", False),
    }
    found = upward_imports(import_graph(fake))
    assert len(found) == 2, found
    assert (
        "fpgym/experts.py:2 (inside a function): fpgym.experts (experts) imports fpgym.eval.runner (eval)" in found[0]
    )
    assert "fpgym/residual/wrapper.py:1: fpgym.residual.wrapper (wrappers) imports fpgym.learn.rl_training" in found[1]


def test_the_checker_flags_a_circle_closed_inside_a_function() -> None:
    fake = {
        "fpgym.eval.a": ("import fpgym.eval.b\n", False),
        "fpgym.eval.b": ("def f():\n    from fpgym.eval import c\n", False),
        "fpgym.eval.c": ("def g():\n    import importlib\n    importlib.import_module('fpgym.eval.a')\n", False),
        "fpgym.eval.d": ("from . import a\n", False),
        "fpgym.eval": ("", True),
    }
    edges = import_graph(fake)
    found = circles(edges)
    assert len(found) == 1 and "fpgym.eval.a ↔ fpgym.eval.b ↔ fpgym.eval.c" in found[0], found
    assert "fpgym/eval/b.py:2 (inside a function) imports fpgym.eval.c" in found[0]
    assert Edge("fpgym.eval.d", "fpgym.eval.a", 1, False) in edges  # a relative import, resolved
    assert circles([Edge("fpgym.x", "fpgym.x", 1, False)])  # a module importing itself


def test_no_retired_path_has_a_module_and_every_new_home_exists() -> None:
    for old, new in RETIRED.items():
        assert old not in MODULES, f"{old} is retired (fpgym.retired.RETIRED) but has a module"
        for target in new:
            assert target in MODULES and importlib.util.find_spec(target) is not None, f"{old} → {target}"


def test_a_retired_path_fails_in_one_line_naming_its_new_home() -> None:
    """``import fpgym.training``, ``fpgym.training`` as an attribute, ``python -m fpgym.bench`` and a name that left
    fpgym.experts: each one line naming where it went (fpgym.retired)."""
    code = f"""
import importlib, fpgym
retired = {dict(RETIRED)!r}
for old, new in retired.items():
    try:
        importlib.import_module(old)
    except ModuleNotFoundError as exc:
        assert str(exc) == f"{{old}} was removed; import {{' / '.join(new)}} instead", exc
    else:
        raise AssertionError(old)
try:
    fpgym.training
except AttributeError as exc:
    assert "fpgym.training was removed; import fpgym.learn.rl_training instead" == str(exc), exc
import fpgym.experts
try:
    fpgym.experts.NAMED
except AttributeError as exc:
    assert str(exc) == "fpgym.experts.NAMED was removed; use fpgym.policies.registry.EXPERTS", exc
"""
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")
    done = subprocess.run([sys.executable, "-m", "fpgym.bench"], capture_output=True, text=True, cwd="/")
    assert done.returncode != 0 and "fpgym.bench was removed; import fpgym.tools.speed instead" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr


DOTTED = re.compile(r"(?<![\w/.-])fpgym(?:\.[A-Za-z_][A-Za-z0-9_]*)+")
"""A dotted fpgym name in text: ``fpgym.eval.runner.rollout`` (an id like ``fpgym/PumaPolish-v0`` is not one)."""
REPO = Path(__file__).resolve().parents[2]


def _resolves(name: str) -> bool:
    """Whether ``name`` is a module, or an attribute chain of one; a retired path (fpgym.retired) counts: it is
    documented where it went."""
    from fpgym.retired import MOVED_NAMES

    if any(name == old or name.startswith(old + ".") for old in (*RETIRED, *MOVED_NAMES)):
        return True
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_every_module_or_attribute_the_docs_and_docstrings_name_exists() -> None:
    """README.md, docs/ and every module of fpgym, baselines and train.py: each dotted ``fpgym.*`` name they write
    imports, or is a retired path naming its new home. A moved or renamed module leaves no stale pointer."""
    files = [
        REPO / "README.md",
        *sorted((REPO / "docs").rglob("*.md")),
        *sorted((REPO / "fpgym").rglob("*.py")),
        *sorted((REPO / "baselines").glob("*.py")),
        REPO / "train.py",
    ]
    stale: dict[str, set[str]] = {}
    for file in files:
        for match in DOTTED.finditer(file.read_text(encoding="utf-8")):
            if not _resolves(match.group(0)):
                stale.setdefault(match.group(0), set()).add(str(file.relative_to(REPO)))
    assert not stale, "; ".join(f"{name} in {', '.join(sorted(where))}" for name, where in sorted(stale.items()))


def test_the_reference_check_sees_a_stale_name() -> None:
    assert _resolves("fpgym.eval.runner.rollout") and _resolves("fpgym.training") and _resolves("fpgym.experts.NAMED")
    assert not _resolves("fpgym.eval.runner.no_such_function") and not _resolves("fpgym.no_such_module")
    assert [m.group(0) for m in DOTTED.finditer("see fpgym.env.ContactEnv, fpgym/PumaPolish-v0 and x.fpgym.y")] == [
        "fpgym.env.ContactEnv"
    ]

"""Dependencies point one way (DESIGN.md section 2), checked on every way a module can name
another: import statements, and ``"module:attribute"`` / dotted-module strings (the
registry's targets, entry points, lazy imports by name).

Layers, lowest first; a layer may name its own and lower layers only:

    baroinv.baroreflex.config, .messages, .model < .data < .estimators < .run
        < baroinv.inverse_ocp, baroinv.neural < baroinv.comparisons.studies
        < baroinv (API, CLI) < baroinv.comparisons.bench (scripts, imported by nothing)
"""

import ast
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: folder of the checkout -> the module name it has once installed
FOLDERS = {"baroreflex": "baroinv.baroreflex", "inverse_ocp": "baroinv.inverse_ocp",
           "neural": "baroinv.neural", "comparisons": "baroinv.comparisons",
           "baroinv": "baroinv"}
#: rank of each layer: a module may name modules of its own rank or lower
RANK = {
    "baroinv.baroreflex.config": 0,  # typed plain-data configs: generic, used by every layer
    "baroinv.baroreflex.messages": 0,  # one-line error text
    "baroinv.baroreflex.model": 0,
    "baroinv.baroreflex.data": 1,
    "baroinv.baroreflex.estimators": 2,
    "baroinv.baroreflex.run": 3,
    "baroinv.baroreflex": 3,  # the package's own __init__
    "baroinv.inverse_ocp": 4,
    "baroinv.neural": 4,
    "baroinv.comparisons.studies": 5,
    "baroinv.comparisons": 5,
    "baroinv": 6,
    "baroinv.comparisons.bench": 7,
}
#: peers of one rank that must not name each other
SEPARATE = {("baroinv.inverse_ocp", "baroinv.neural"), ("baroinv.neural", "baroinv.inverse_ocp")}
NAME = re.compile(r"(?<![\w.])baroinv(?:\.\w+)+")


def layer_of(module: str) -> str:
    """The longest layer prefix of a dotted module name."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        head = ".".join(parts[:k])
        if head in RANK:
            return head
    raise KeyError(module)


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    parts[0] = FOLDERS[parts[0]]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


LIBRARY = sorted(p for folder in FOLDERS for p in (ROOT / folder).rglob("*.py"))
KNOWN = {module_name(p) for p in LIBRARY}


def _known_prefix(dotted: str) -> str | None:
    """The longest project module ``dotted`` starts with, other than the bare package."""
    parts = dotted.split(".")
    for k in range(len(parts), 1, -1):
        if ".".join(parts[:k]) in KNOWN:
            return ".".join(parts[:k])
    return None


def _strip_docstrings(tree):
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        first = body[0] if isinstance(body, list) and body else None
        if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                and isinstance(first.value.value, str):
            first.value.value = ""
    return tree


def violations(path: Path) -> list[str]:
    me = module_name(path)
    mine = layer_of(me)
    tree = _strip_docstrings(ast.parse(path.read_text(encoding="utf-8"), str(path)))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            # a string names a module when it starts with one ("pkg.mod:attr", "pkg.mod.attr");
            # "baroinv.methods" (an entry-point group) or ".baroinv.lock" name none
            names |= {m for m in map(_known_prefix, NAME.findall(node.value)) if m}
    bad = []
    for name in sorted(n for n in names if n == "baroinv" or n.startswith("baroinv.")):
        other = layer_of(name)
        if RANK[other] > RANK[mine] or (mine, other) in SEPARATE:
            bad.append(f"{me} names {name}")
    return bad




@pytest.mark.parametrize("folder", sorted(FOLDERS))
def test_modules_name_only_their_own_or_lower_layers(folder):
    wrong = [v for p in sorted((ROOT / folder).rglob("*.py")) for v in violations(p)]
    assert not wrong, "against the layering:\n" + "\n".join(wrong)


def test_nothing_imports_the_benchmark_scripts():
    wrong = [v for p in LIBRARY if layer_of(module_name(p)) != "baroinv.comparisons.bench"
             for v in violations(p) if "baroinv.comparisons.bench" in v.split(" names ")[1]]
    assert not wrong


def test_entry_points_point_into_the_package():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    targets = list(project["scripts"].values())
    for group in project.get("entry-points", {}).values():
        targets += list(group.values())
    for target in targets:
        module = target.split(":")[0]
        assert module.startswith("baroinv."), target
        layer_of(module)


def test_the_checker_sees_a_violation(tmp_path, monkeypatch):
    bad = ROOT / "baroreflex" / "model" / "_layering_probe.py"
    monkeypatch.setattr(Path, "read_text", lambda self, encoding=None: (
        "def f():\n    from baroinv.cli import main\n"
        "    return 'baroinv.baroreflex.run.pipeline:solve_file'\n"))
    found = violations(bad)
    probe = "baroinv.baroreflex.model._layering_probe names"
    assert found == [f"{probe} baroinv.baroreflex.run.pipeline", f"{probe} baroinv.cli"]


def test_no_import_cycle_between_modules():
    """Imports, lazy ones inside functions included, form no cycle between modules."""
    graph = {}
    for path in LIBRARY:
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                deps.add(node.module)
                deps |= {f"{node.module}.{a.name}" for a in node.names}
        graph[module_name(path)] = deps
    known = set(graph)
    graph = {m: {d for d in deps if d in known and d != m} for m, deps in graph.items()}
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = 1
        for d in graph[m]:
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d] if d in stack else [m, d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    # a package's __init__ importing its own submodule is not a cycle of ideas
    cycles = [c for c in cycles if not all(x.startswith(c[0]) or c[0].startswith(x) for x in c)]
    assert not cycles, cycles

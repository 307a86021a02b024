"""The package's layout stays true: no import cycles, imports point down the data flow, and the
learners never touch gymnasium. Every import counts, including those inside functions."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "jaxlander"
SHARED = {"lander", "io", "provenance", "stats", "arguments"}  # top-level: everyone may import
# Layer of each top-level part: a module may import its own layer or lower ones only.
LAYERS = {
    "shared": 0,
    "env": 1,
    "agents": 1,
    "train": 2,
    "analysis": 3,
    "sweep": 4,
    "bench": 4,
    "report": 5,
    "cli": 6,
    "api": 7,
}
# Parts of one layer that must not import each other.
SEPARATE = [{"env", "agents"}, {"sweep", "bench"}]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def part(module: str) -> str:
    pieces = module.split(".")
    if len(pieces) == 1 or pieces[-1] == "__main__":  # `python -m` entry points sit on top
        return "api"
    return "shared" if pieces[1] in SHARED else pieces[1]


def imports_of(module: str) -> set[str]:
    """The jaxlander modules `module` imports (a `from pkg import name` counts as pkg.name when
    that is a module)."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [
                f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in MODULES else node.module
                for a in node.names
            ]
        else:
            continue
        found.update(n for n in names if n.split(".")[0] == "jaxlander" and n != module)
    return found


GRAPH = {m: imports_of(m) for m in MODULES}


def test_every_import_resolves_to_a_module_of_the_package():
    unknown = {(m, i) for m, deps in GRAPH.items() for i in deps if i not in MODULES}
    assert not unknown


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_no_import_cycles():
    assert find_cycle(GRAPH) is None, " -> ".join(find_cycle(GRAPH))


def test_the_cycle_finder_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_imports_point_down_the_data_flow():
    upward = []
    for m, deps in GRAPH.items():
        for dep in deps:
            a, b = part(m), part(dep)
            if LAYERS[b] > LAYERS[a] or (a != b and {a, b} in SEPARATE):
                upward.append(f"{m} ({a}) imports {dep} ({b})")
    assert not upward, "\n".join(upward)


def test_shared_modules_import_nothing_of_the_package():
    for name in SHARED:
        assert not GRAPH[f"jaxlander.{name}"], name


@pytest.mark.parametrize("library", ["gymnasium", "Box2D"])
def test_agents_never_import_gymnasium(library):
    for m, path in MODULES.items():
        if part(m) != "agents":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        names += [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module]
        assert not [n for n in names if n.split(".")[0] == library], m


def test_every_subpackage_says_what_lives_there_and_what_it_may_import():
    for init in PACKAGE.glob("*/__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8"))) or ""
        assert "import" in doc.lower() and len(doc.splitlines()) >= 3, init


def test_layer_test_catches_an_upward_import(tmp_path):
    """The rule itself: agents importing train would be reported."""
    assert (
        LAYERS[part("jaxlander.train.sarsa_trainer")]
        > LAYERS[part("jaxlander.agents.sarsa_learner")]
    )
    assert {part("jaxlander.env.make"), part("jaxlander.agents.dqn_learner")} in SEPARATE


# `python -m` entry points whose commands the committed results record (results/*/README.md):
# renaming one would leave those commands pointing nowhere, so they keep their names.
RECORDED_ENTRY_POINTS = {
    "jaxlander.sweep.publish": "results/robust/README.md",
}


def test_no_two_modules_share_a_basename():
    """A traceback line names a module by its file name: "dqn.py" must say which one."""
    by_basename: dict[str, list[str]] = {}
    for module, path in MODULES.items():
        if path.name not in ("__init__.py", "__main__.py") and module not in RECORDED_ENTRY_POINTS:
            by_basename.setdefault(path.name, []).append(module)
    assert {name: mods for name, mods in by_basename.items() if len(mods) > 1} == {}


def test_the_basenames_kept_twice_are_recorded_commands():
    for module, readme in RECORDED_ENTRY_POINTS.items():
        text = (PACKAGE.parent / readme).read_text(encoding="utf-8")
        assert f"python -m {module}" in text, (module, readme)

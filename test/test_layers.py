"""The layers of docs/DESIGN.md, enforced over the import graph: every import statement in
the package (module level or inside a function) goes down the table, the core imports no
ROS, torch or simulator, and only the nodes import rclpy."""
import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "diseil_ros"
FOUNDATION = {"config", "paths"}
GENERATED = {"msg", "srv"}  # the rosidl interfaces

# layer -> the package's layers it may import (docs/DESIGN.md, "Layers")
MAY_IMPORT: dict[str, set[str]] = {
    "paths": set(),
    "core": set(),
    "config": {"core", "paths"},
    "constraints": {"core"},
    "tasks": {"core", "constraints", *FOUNDATION},
    "policies": {"tasks", *FOUNDATION},
    "reasoning": {"core", "constraints", "tasks", *FOUNDATION},
    "acquisition": {"core", "constraints", "tasks", "policies", "reasoning", *FOUNDATION},
    "runner": {"core", "constraints", "tasks", "policies", "reasoning", "acquisition",
               *FOUNDATION},
    "recording": {"core", "tasks", "reasoning", "acquisition", *FOUNDATION, *GENERATED},
    "run": {"core", "constraints", "tasks", "policies", "reasoning", "acquisition", "runner",
            "recording", *FOUNDATION, *GENERATED},
    "station": {"core", *FOUNDATION},
    "nodes": {"core", "constraints", "tasks", "policies", "reasoning", "acquisition", "runner",
              "recording", "station", *FOUNDATION, *GENERATED},
    "graph": {"core", "constraints", "tasks", "policies", "reasoning", "acquisition", "runner",
              "recording", "run", "nodes", *FOUNDATION, *GENERATED},
    "analysis": {"core", "constraints", "tasks", "policies", "reasoning", "acquisition",
                 "runner", "recording", "run", "nodes", "graph", *FOUNDATION, *GENERATED},
}
TOP = {"cli", "cli_parser", "__init__"}  # the command line: may import any layer

# third-party packages only some layers may import
ONLY_IN = {
    "rclpy": {"nodes", "graph", "recording"}, "rcl_interfaces": {"nodes"},
    "sensor_msgs": {"nodes", "recording"},
    "torch": {"policies", "acquisition"},
    "mujoco": {"tasks"}, "robosuite": {"tasks"}, "gym_pusht": {"tasks"}, "pymunk": {"tasks"},
}
CORE_THIRD_PARTY = {"numpy", "sklearn", "pydantic"}


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
        elif isinstance(node, ast.ImportFrom) and node.level:
            raise AssertionError(f"{path}:{node.lineno}: relative import; name the package")
    return out


MODULES = sorted(p for p in PACKAGE.rglob("*.py"))


def test_every_layer_of_the_package_is_in_the_table():
    layers = {_layer(p) for p in MODULES}
    assert layers - TOP <= set(MAY_IMPORT), layers - TOP - set(MAY_IMPORT)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_go_down_the_layers(path):
    layer = _layer(path)
    wrong = []
    for line, name in _imports(path):
        top, *rest = name.split(".")
        if top == "diseil_ros" and rest:
            target = rest[0]
            if layer not in TOP and target != layer and target not in MAY_IMPORT[layer]:
                wrong.append(f"line {line}: {layer} imports {name}")
        elif top in ONLY_IN and layer not in ONLY_IN[top] and layer not in TOP:
            wrong.append(f"line {line}: {layer} imports {top} (only {sorted(ONLY_IN[top])} may)")
        elif (layer == "core" and top != "diseil_ros" and top not in sys.stdlib_module_names
              and top not in CORE_THIRD_PARTY):
            wrong.append(f"line {line}: the core imports {top}")
    assert not wrong, "\n".join(wrong)


def test_the_check_catches_an_upward_import(tmp_path, monkeypatch):
    """The rule itself: a core module importing a node, or torch, is caught."""
    fake = tmp_path / "diseil_ros"
    (fake / "core").mkdir(parents=True)
    bad = fake / "core" / "bad.py"
    bad.write_text("import torch\nimport yaml\n\ndef f():\n    from diseil_ros.nodes import topics\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    with pytest.raises(AssertionError, match=r"(?s)line 1: core imports torch.*line 2: the core "
                                             r"imports yaml.*line 5: core imports diseil_ros\.nodes"):
        test_imports_go_down_the_layers(bad)


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(("diseil_ros", *parts))


def _module_graph(paths: list[Path]) -> dict[str, set[str]]:
    """module -> the package's modules it imports (module level or in a function; ``from
    package import module`` counts as importing the module)."""
    names = {_module_name(p): p for p in paths}
    graph: dict[str, set[str]] = {}
    for name, path in names.items():
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                targets |= {f"{node.module}.{a.name}" for a in node.names} | {node.module}
        graph[name] = {t for t in targets if t in names and t != name
                       and not name.startswith(t + ".")}  # a package's __init__ is not a cycle
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_layer_table_has_no_cycle():
    assert _cycles({k: set(v) & set(MAY_IMPORT) for k, v in MAY_IMPORT.items()}) == []


def test_no_module_imports_itself_round_a_cycle():
    """Lazy imports included: a function-local import that closes a loop is still a cycle."""
    assert _cycles(_module_graph(MODULES)) == []


def test_the_cycle_check_catches_a_lazy_cycle(tmp_path, monkeypatch):
    fake = tmp_path / "diseil_ros"
    (fake / "runner").mkdir(parents=True)
    (fake / "runner" / "a.py").write_text("from diseil_ros.runner import b\n")
    (fake / "runner" / "b.py").write_text("def f():\n    from diseil_ros.runner.a import x\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    paths = sorted(fake.rglob("*.py"))
    assert _cycles(_module_graph(paths)) == [["diseil_ros.runner.a", "diseil_ros.runner.b"]]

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
    "recording": {"core", "tasks", *FOUNDATION, *GENERATED},
    "station": {"core", *FOUNDATION},
    "nodes": {"core", "constraints", "tasks", "policies", "reasoning", "acquisition", "runner",
              "recording", "station", *FOUNDATION, *GENERATED},
    "analysis": {"core", "constraints", "tasks", "policies", "reasoning", "acquisition",
                 "runner", "recording", "nodes", *FOUNDATION, *GENERATED},
}
TOP = {"cli", "cli_parser", "__init__"}  # the command line: may import any layer

# third-party packages only some layers may import
ONLY_IN = {
    "rclpy": {"nodes"}, "rcl_interfaces": {"nodes"}, "sensor_msgs": {"nodes"},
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

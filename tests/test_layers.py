"""The package's import layers (docs/api.md, "Layout"): every import of a vivjax module by
another, at module level or inside a function, goes down the layers, never up.

The layers, from the bottom: the base modules (no vivjax imports at all), then ``_exit``
(the exit statuses of the error families); the model and the physics (one layer: the
model's types hold the physics' interfaces, the physics reads the model); the solvers; io;
post; the jobs built on them (pipeline, then sweep, viv and calibration); the CLI (``cli``
and its verbs, ``_cli``) and the package's namespace on top.
"""

import ast
import graphlib
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "vivjax"

BASE = {"_version", "_precision", "_lazy", "_errors", "_progress", "_interrupts", "_workers"}
#: the layers a layer may import, besides itself
ALLOWED = {
    **{name: set() for name in BASE},
    "_exit": {"_errors", "_interrupts"},  # the exit statuses of the error families
    "_model": BASE | {"_physics"},
    "_physics": BASE | {"_model"},
    "_solvers": BASE | {"_model", "_physics"},
    "_io": BASE | {"_exit", "_model", "_physics"},
    "post": BASE | {"_model", "_physics", "_solvers", "_io"},
    "_pipeline": BASE | {"_model", "_physics", "_solvers", "_io", "post"},
    "sweep": BASE | {"_exit", "_model", "_physics", "_solvers", "_io", "post", "_pipeline"},
    "viv": BASE | {"_model", "_physics", "_solvers", "_io", "post", "_pipeline"},
    "calibration": BASE | {"_exit", "_model", "_physics", "_solvers", "_io", "post"},
}
TOP = {"cli", "_cli", "__init__"}  # may import anything


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported vivjax module) for every import in the file, nested ones included."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "vivjax" or node.module.startswith("vivjax."):
                # the name may be a submodule (``from vivjax.sweep import distributed``)
                found += [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("vivjax.")]
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            found.append((node.lineno, "relative import"))
    return found


def test_every_module_has_a_layer():
    layers = {
        _layer("vivjax." + p.relative_to(SRC).with_suffix("").parts[0]) for p in SRC.rglob("*.py")
    }
    assert layers <= set(ALLOWED) | TOP, sorted(layers - set(ALLOWED) - TOP)


def test_imports_go_down_the_layers():
    wrong = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC)
        own = _layer("vivjax." + rel.with_suffix("").parts[0])
        if own in TOP:
            continue
        for line, target in _imports(path):
            if target == "relative import":
                wrong.append(f"{rel}:{line}: a relative import (vivjax uses absolute ones)")
                continue
            layer = _layer(target)
            if layer != own and layer not in ALLOWED[own]:
                wrong.append(f"{rel}:{line}: {own} imports {target} ({layer})")
    assert not wrong, "\n".join(wrong)


def _module(path: Path) -> str:
    return ".".join(("vivjax", *path.relative_to(SRC).with_suffix("").parts)).removesuffix(
        ".__init__"
    )


def test_no_module_imports_itself_through_others():
    """No import cycle between modules, nested imports included (a cycle that only works
    because one side imports inside a function still ties the two modules together)."""
    modules = {_module(p): p for p in SRC.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        deps = set()
        for _, target in _imports(path):
            while target not in modules and "." in target:
                target = target.rsplit(".", 1)[0]  # an attribute of a module
            if target in modules and target not in (name, "vivjax"):
                deps.add(target)
        graph[name] = deps
    graphlib.TopologicalSorter(graph).prepare()  # CycleError names the cycle


def test_the_rules_reject_an_upward_import(tmp_path):
    """The check itself: a physics module that imports post is reported."""
    module = tmp_path / "bad.py"
    module.write_text("def f():\n    from vivjax.post._fatigue import miner\n")
    ((line, target),) = _imports(module)
    assert (line, target) == (2, "vivjax.post._fatigue.miner")
    assert _layer(target) not in ALLOWED["_physics"]

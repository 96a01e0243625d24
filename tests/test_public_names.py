"""The public namespaces: what each ``__all__`` lists resolves and is in docs/api.md, and the
README, the docs, the experiments and the notebooks use only those names.

The public namespaces are ``vivjax``, ``vivjax.post``, ``vivjax.viv``, ``vivjax.sweep`` and
``vivjax.calibration``; a name of any other module, or one in no ``__all__``, is internal
(the tests may use it, the examples may not).
"""

import ast
import importlib
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api.md"
NAMESPACES = ("vivjax", "vivjax.post", "vivjax.viv", "vivjax.sweep", "vivjax.calibration")

#: benchmark scripts that time internal functions one by one, and why they may import them
MEASURES_INTERNALS = {
    "experiments/bench/profile_rhs.py": "times each term of the right-hand side alone",
    "experiments/bench/damped.py": "times the phases of what `vivjax run` does",
    "experiments/bench/timing.py": "times the right-hand side and the solvers' inner terms",
    "experiments/bench/calibration_dask.py": "sets up JAX and Dask as `vivjax calibrate` does",
}


def _public(namespace: str) -> set[str]:
    return set(importlib.import_module(namespace).__all__)


@pytest.mark.parametrize("namespace", NAMESPACES)
def test_every_public_name_resolves(namespace):
    module = importlib.import_module(namespace)
    names = module.__all__
    assert len(names) == len(set(names)), "a name is listed twice"
    for name in names:
        assert not name.startswith("_") or name == "__version__", name
        assert getattr(module, name) is not None, name
        assert name in dir(module), name


def test_importing_the_namespaces_does_not_import_jax():
    code = (
        "import sys, vivjax, vivjax.post, vivjax.viv, vivjax.sweep, vivjax.calibration\n"
        "assert 'jax' not in sys.modules, sorted(m for m in sys.modules if 'jax' in m)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr[-2000:]


def _api_sections() -> dict[str, str]:
    """The text of docs/api.md per namespace: a ``##`` section whose heading names
    namespaces (```vivjax.post```) belongs to each of them, every other one to ``vivjax``."""
    sections = dict.fromkeys(NAMESPACES, "")
    for part in re.split(r"^(?=## )", API.read_text(), flags=re.M):
        heading = part.splitlines()[0] if part else ""
        named = [ns for ns in NAMESPACES if f"`{ns}`" in heading] or ["vivjax"]
        for ns in named:
            sections[ns] += part
    return sections


@pytest.mark.parametrize("namespace", NAMESPACES)
def test_docs_api_lists_every_public_name(namespace):
    text = _api_sections()[namespace]
    missing = [n for n in sorted(_public(namespace)) if not re.search(rf"`{n}\b", text)]
    assert not missing, f"docs/api.md, the {namespace} section, does not list {missing}"


def _python_sources() -> list[tuple[str, str]]:
    """(where, code) for every piece of Python a user reads: the python blocks of the README
    and docs, the scripts of the experiments and the calibration campaigns, the notebooks'
    scripts and their code cells."""
    sources = []
    for md in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for i, block in enumerate(re.findall(r"```python\n(.*?)```", md.read_text(), re.S)):
            sources.append((f"{md.relative_to(ROOT)} python block {i + 1}", block))
    scripts = [
        *sorted((ROOT / "experiments").rglob("*.py")),
        *sorted((ROOT / "calibration").rglob("*.py")),
        *(ROOT / "notebooks").glob("*.py"),
    ]
    for py in scripts:
        sources.append((str(py.relative_to(ROOT)), py.read_text()))
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        cells = json.loads(nb.read_text())["cells"]
        for i, cell in enumerate(c for c in cells if c["cell_type"] == "code"):
            code = "".join(cell["source"])
            code = "\n".join(
                "" if line.lstrip().startswith(("%", "!")) else line for line in code.splitlines()
            )
            sources.append((f"{nb.relative_to(ROOT)} code cell {i + 1}", code))
    return sources


def _dotted(node) -> str | None:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        return ".".join([node.id, *reversed(parts)])
    return None


def non_public_uses(code: str) -> list[str]:
    """What ``code`` takes from vivjax that no public namespace lists."""
    public = {ns: _public(ns) for ns in NAMESPACES}
    wrong = []

    def check(dotted: str, lineno: int, imported: bool):
        """``dotted``: a module or ``module.name``; ``imported``: from an import statement."""
        parts = dotted.split(".")
        for k in range(len(parts), 0, -1):
            ns = ".".join(parts[:k])
            if ns in public:
                break
        rest = parts[k:]
        if not rest:
            return
        if rest[0] not in public[ns] or (imported and len(rest) > 1):
            wrong.append(f"line {lineno}: {dotted}")

    aliases = {"vivjax": "vivjax"}  # a fragment of a page may use it without importing it
    try:
        tree = ast.parse(code)
    except SyntaxError:  # a block of signatures: the lines that are Python on their own
        lines = []
        for line in code.splitlines():
            try:
                ast.parse(line)
            except SyntaxError:
                line = ""
            lines.append(line)
        tree = ast.parse("\n".join(lines))
    for node in ast.walk(tree):
        for child in ast.iter_child_nodes(node):
            child._parent = node  # type: ignore[attr-defined]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "vivjax":
                    check(a.name, node.lineno, True)
                    aliases[a.asname or "vivjax"] = a.name if a.asname else "vivjax"
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.split(".")[0] == "vivjax":
                for a in node.names:
                    check(f"{node.module}.{a.name}", node.lineno, True)
                    if f"{node.module}.{a.name}" in public:  # from vivjax import post
                        aliases[a.asname or a.name] = f"{node.module}.{a.name}"
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and not isinstance(
            getattr(node, "_parent", None), ast.Attribute
        ):
            dotted = _dotted(node)
            if dotted and dotted.split(".")[0] in aliases:
                head, *tail = dotted.split(".")
                check(".".join([aliases[head], *tail]), node.lineno, False)
    return sorted(set(wrong))


def test_the_check_finds_internal_names():
    code = (
        "import vivjax\nimport vivjax.sweep\nfrom vivjax._physics.lift import _cross_flow\n"
        "from vivjax import load_config, rhs\nvivjax.sweep.run_sweep\nvivjax.io.config.x\n"
        "vivjax.solve_statics(1)\nfrom vivjax import post\npost.fatigue.x\n"
    )
    assert non_public_uses(code) == [
        "line 3: vivjax._physics.lift._cross_flow",
        "line 4: vivjax.rhs",
        "line 6: vivjax.io.config.x",
        "line 9: vivjax.post.fatigue.x",
    ]


def test_examples_use_only_public_names():
    wrong = []
    for where, code in _python_sources():
        if where in MEASURES_INTERNALS:
            continue
        wrong += [f"{where}, {line}" for line in non_public_uses(code)]
    assert not wrong, "\n".join(wrong)


def test_every_module_behind_the_namespaces_is_private():
    """A module is a public namespace, the console entry point ``vivjax.cli``, or private:
    its name or a package above it begins with ``_``."""
    src = ROOT / "src"
    public = {*NAMESPACES, "vivjax.cli"}
    wrong = []
    for path in sorted((src / "vivjax").rglob("*.py")):
        name = ".".join(path.relative_to(src).with_suffix("").parts).removesuffix(".__init__")
        if name in public:
            continue
        if not any(part.startswith("_") for part in name.split(".")[1:]):
            wrong.append(name)
    assert not wrong, f"public modules outside the namespaces: {wrong}"

"""The shape of the package (docs/development.md): imports flow one way, the product never
imports its checks, no module does too many jobs, the README stays a quickstart."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "generator"
MAX_MODULE_LINES = 400


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["gen_rp"] + parts)


def _is_module(dotted: str) -> bool:
    rel = Path(*dotted.split(".")[1:])
    return (PKG / rel).with_suffix(".py").is_file() or (PKG / rel / "__init__.py").is_file()


def _imports(path: Path) -> set:
    """Every gen_rp module `path` imports, at any depth of the file (lazy imports count)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("gen_rp")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("gen_rp"):
                continue
            for a in node.names:  # `from . import x` names the module x, not the package
                sub = f"{mod}.{a.name}"
                out.add(sub if _is_module(sub) else mod)
    return out


def _graph() -> dict:
    modules = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        deps = {d for d in _imports(path) if d in modules and d != name}
        graph[name] = deps
    return graph


def test_the_import_graph_has_no_cycle():
    graph = _graph()
    state, path = {}, []

    def visit(m):
        state[m] = "open"
        path.append(m)
        for d in sorted(graph[m]):
            if d == "gen_rp":  # the package's __init__ (version only) is a leaf
                continue
            if state.get(d) == "open":
                cycle = path[path.index(d):] + [d]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        path.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_no_product_module_imports_a_check():
    bad = [f"{m} imports {d}" for m, deps in _graph().items() if not m.startswith("gen_rp.checks")
           for d in deps if d.startswith("gen_rp.checks")]
    assert not bad, "; ".join(bad)


def test_the_graph_sees_imports():
    """The two tests above would pass on an empty graph: make sure it is not."""
    graph = _graph()
    assert "gen_rp.description" in graph["gen_rp.derive.gibbs_appell"]
    assert "gen_rp.params" in graph["gen_rp.checks.reference"]


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(PKG)))
def test_module_size(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f"{path.relative_to(ROOT)} has {lines} lines (at most {MAX_MODULE_LINES})"


def test_readme_is_a_quickstart_and_docs_are_by_subject():
    readme = (ROOT / "README.md").read_text().splitlines()
    assert len(readme) <= 220, f"README.md has {len(readme)} lines"
    pages = {p.name for p in (ROOT / "docs").glob("*.md")}
    for page in ("cli.md", "robot-files.md", "c-api.md", "simulation.md", "embedded.md", "compare.md",
                 "benchmarks.md", "development.md", "model.md"):
        assert page in pages, f"docs/{page} is missing"
    text = "\n".join(readme)
    for page in sorted(pages):  # every page reachable from the README
        assert f"docs/{page}" in text, f"README.md does not link docs/{page}"

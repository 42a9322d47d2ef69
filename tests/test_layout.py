"""The package's layout: no import cycles between analyser's modules, and no import hidden in
a function, except of the modules that need matplotlib (heavy, and only for figures and reports)."""

import ast
from pathlib import Path

import networkx as nx

import analyser
from analyser import robots

ROOT = Path(analyser.__file__).parent
LAZY_ALLOWED = {"analyser.io.plot", "analyser.io.drawing",
                "analyser.io.report",          # its figures need matplotlib (report_figures)
                "analyser.io.report_sweep"}    # its figures need matplotlib (sweep_figures)


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    out["analyser.robots"] = Path(robots.__file__)   # the top-level robots/ folder, installed as analyser.robots
    return out


def _imports(name: str, path: Path, known: set[str]):
    """(imported module, at module level?) for each import of an analyser module in ``path``."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    top_level = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            # "from X import y" imports the module X.y when there is one, else X
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for t in targets:
            if t in known:
                yield t, id(node) in top_level


def test_no_import_cycles():
    mods = _modules()
    G = nx.DiGraph()
    G.add_nodes_from(mods)
    for name, path in mods.items():
        for target, _ in _imports(name, path, set(mods)):
            if target != name:
                G.add_edge(name, target)
    cycles = list(nx.simple_cycles(G))
    assert cycles == [], f"import cycles: {cycles[:5]}"
    assert G.number_of_edges() > 50           # the walk does see the imports


def test_imports_inside_functions_only_for_figures():
    mods = _modules()
    hidden = sorted((name, target) for name, path in mods.items()
                    for target, top in _imports(name, path, set(mods)) if not top and target not in LAZY_ALLOWED)
    assert hidden == []


def test_the_stages_are_folders():
    assert {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()} >= \
        {"model", "numerics", "sets", "io"}

"""The package's import arrows run one way: front ends -> search -> policy -> core (DESIGN §3)."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "hybridnest"
# the modules that sit on top of api.solve: the CLI, the package's exports, batch solving, the KiKit plugin
FRONT_ENDS = {"__init__", "__main__", "cli", "api", "batch", "kikit_layout"}


def imported(path: Path) -> set[str]:
    """The hybridnest subpackages and top modules a file imports, at any depth (lazy imports too)."""
    names = set()
    sub = path.parent.relative_to(PACKAGE).parts
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                names.add(node.module or "")
            else:   # relative: resolve against the file's own package
                base = ("hybridnest", *sub[:len(sub) - node.level + 1])
                names.add(".".join(base + ((node.module,) if node.module else ())))
    return {n.split(".")[1] for n in names if n.startswith("hybridnest.") and n.count(".") >= 1}


def test_core_imports_neither_policy_nor_search_and_policy_not_search():
    above = {"core": {"policy", "search"} | FRONT_ENDS, "policy": {"search"} | FRONT_ENDS, "search": FRONT_ENDS}
    bad = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        layer = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        if layer in FRONT_ENDS:
            continue
        forbidden = above.get(layer, above["core"])
        bad += [f"{rel} imports hybridnest.{u}" for u in sorted(imported(path) & forbidden)]
    assert not bad, bad

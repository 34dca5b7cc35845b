"""The import graph of vopf's two packages: figures and a picture.

    python docs/scripts/architecture.py                 # print the figures
    python docs/scripts/architecture.py --plot docs/figures/architecture.png

Figures, from the code as it stands (grimp's import graph, `ast` for the
imports inside functions):

- modules per folder (package);
- import depth: the longest chain of imports between vopf modules, counted in
  modules (import cycles are condensed first, and reported);
- imports inside functions: ``import``/``from`` statements in a function body
  that name a vopf module or a third-party package.

The picture draws the layers (vopf_study's subpackages, then vopf_runtime) as
rows, and one arrow for each pair of layers that import one from another,
labelled with the number of module imports behind it.
"""

from __future__ import annotations

import argparse
import ast
import sys
import tomllib
from collections import Counter, defaultdict
from pathlib import Path

import grimp

PACKAGES = ("vopf_study", "vopf_runtime")
ROOT = Path(__file__).resolve().parents[2]


def build_graph() -> grimp.ImportGraph:
    sys.path.insert(0, str(ROOT))
    return grimp.build_graph(*PACKAGES, cache_dir=None)


def folder_of(module: str, graph: grimp.ImportGraph) -> str:
    """The package a module sits in (a package's ``__init__`` counts as its own)."""
    if graph.find_children(module):  # a package: its __init__ lives in it
        return module
    return module.rpartition(".")[0] or module


def modules_per_folder(graph: grimp.ImportGraph) -> dict[str, int]:
    counts: Counter[str] = Counter()
    for module in graph.modules:
        path = module_path(module)
        if path is not None and path.name != "__init__.py":
            counts[folder_of(module, graph)] += 1
    return dict(sorted(counts.items()))


def module_path(module: str) -> Path | None:
    base = ROOT.joinpath(*module.split("."))
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def strongly_connected(graph: grimp.ImportGraph) -> list[set[str]]:
    """Tarjan's components with more than one module: the import cycles."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(comp)

    sys.setrecursionlimit(10_000)
    for v in sorted(graph.modules):
        if v not in index:
            visit(v)
    return out


def import_depth(graph: grimp.ImportGraph) -> int:
    """The longest import chain in modules, cycles condensed to one node each."""
    comps = strongly_connected(graph)
    rep = {m: min(c) for c in comps for m in c}
    node = {m: rep.get(m, m) for m in graph.modules}
    edges: dict[str, set[str]] = defaultdict(set)
    for m in graph.modules:
        for w in graph.find_modules_directly_imported_by(m):
            if node[m] != node[w]:
                edges[node[m]].add(node[w])
    memo: dict[str, int] = {}

    def depth(v: str) -> int:
        if v not in memo:
            memo[v] = 1 + max((depth(w) for w in edges[v]), default=0)
        return memo[v]

    return max(depth(v) for v in set(node.values()))


def imports_in_functions() -> list[tuple[str, int, str]]:
    """(file, line, module) of every import inside a function body."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for fn in ast.walk(tree):
                if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                    continue
                for node in ast.walk(fn):
                    if isinstance(node, ast.Import):
                        names = [a.name for a in node.names]
                    elif isinstance(node, ast.ImportFrom):
                        names = ["." * node.level + (node.module or "")]
                    else:
                        continue
                    rel = path.relative_to(ROOT).as_posix()
                    found.extend((rel, node.lineno, n) for n in names)
    return sorted(set(found))


def declared_layers() -> list[str]:
    """The layers of vopf_study's layers contract in pyproject.toml, top first."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    for contract in config["tool"]["importlinter"]["contracts"]:
        if contract["type"] == "layers" and contract["containers"] == ["vopf_study"]:
            return list(contract["layers"])
    raise SystemExit("pyproject.toml: no layers contract for vopf_study")


def layer_of(module: str) -> str:
    parts = module.split(".")
    if parts[0] == "vopf_runtime":
        return (
            "vopf_runtime"
            if len(parts) < 3 or parts[1] != "integrations"
            else "vopf_runtime.integrations"
        )
    return ".".join(parts[:2])


def plot(graph: grimp.ImportGraph, out: Path) -> None:
    # matplotlib only for the picture
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    edges: Counter[tuple[str, str]] = Counter()
    for m in graph.modules:
        for w in graph.find_modules_directly_imported_by(m):
            a, b = layer_of(m), layer_of(w)
            if a != b:
                edges[(a, b)] += 1
    # rows top to bottom: the package's public names, the layers of the contract in
    # pyproject.toml (siblings side by side), then the runtime
    order = [["vopf_study"]]
    order += [[f"vopf_study.{n.strip()}" for n in row.split("|")] for row in declared_layers()]
    order += [["vopf_runtime.integrations"], ["vopf_runtime"]]
    rows = dict(enumerate(reversed(order)))
    pos = {}
    for r, names in rows.items():
        for i, name in enumerate(names):
            pos[name] = ((i + 0.5) / len(names), r)
    fig, ax = plt.subplots(figsize=(9, 1.0 + 0.9 * len(rows)))
    for k, ((a, b), n) in enumerate(sorted(edges.items())):
        (x0, y0), (x1, y1) = pos[a], pos[b]
        back = y1 >= y0  # an upward or sideways import: the layers contract forbids it
        span = abs(y0 - y1)
        # an import that skips layers bends, alternately left and right, past the boxes between
        rad = 0.0 if span <= 1 and x0 == x1 else (0.12 + 0.03 * span) * (1 if k % 2 else -1)
        ax.annotate(
            "",
            xy=(x1, y1 + 0.14),
            xytext=(x0, y0 - 0.14),
            arrowprops={
                "arrowstyle": "->",
                "color": "crimson" if back else "0.5",
                "lw": 0.5 + 0.2 * min(n, 8),
                "connectionstyle": f"arc3,rad={rad}",
                "shrinkA": 2,
                "shrinkB": 2,
            },
        )
    counts = Counter(
        layer_of(m)
        for m in graph.modules
        if module_path(m) and module_path(m).name != "__init__.py"
    )
    for name, (x, y) in pos.items():
        ax.text(
            x,
            y,
            f"{name}\n{counts[name]} module{'s' if counts[name] != 1 else ''}"
            if counts[name]
            else f"{name}\n(public names)",
            ha="center",
            va="center",
            fontsize=8,
            bbox={
                "boxstyle": "round",
                "fc": "#e8f0fa" if name.startswith("vopf_study") else "#eaf6ea",
                "ec": "0.4",
            },
        )
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.6, max(rows) + 0.6)
    ax.axis("off")
    ax.set_title(
        "vopf's import graph by layer (python docs/scripts/architecture.py --plot ...):\n"
        "arrows from importer to imported, wider for more module imports; red: against the layers",
        fontsize=9,
    )
    fig.subplots_adjust(left=0.02, right=0.98, top=0.95, bottom=0.01)
    sys.path.insert(0, str(ROOT))
    from vopf_study.figures.png import save_png  # the project's atomic PNG writer

    save_png(fig, out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, help="write the layer picture to this PNG")
    args = parser.parse_args(argv)
    graph = build_graph()
    print("modules per folder:")
    for folder, n in modules_per_folder(graph).items():
        print(f"  {folder:36s} {n}")
    cycles = strongly_connected(graph)
    print(f"import depth (longest chain, modules): {import_depth(graph)}")
    print(f"import cycles: {len(cycles)}" + "".join(f"\n  {sorted(c)}" for c in cycles))
    inside = imports_in_functions()
    print(f"imports inside functions: {len(inside)}")
    for rel, line, name in inside:
        print(f"  {rel}:{line}  {name}")
    if args.plot:
        plot(graph, args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

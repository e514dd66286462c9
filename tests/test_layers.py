"""Imports point down the layers and never in a circle (checked on grimp's import graph).

The layers, top to bottom (a package may import only packages below it; siblings on one line with
``|`` may not import each other):

    app.cli, app.commands      the command line: wires every tool together
    training                   model training, export and calibration (uses bench's latency probe)
    bench                      measurement commands: drive the app's pipeline, sinks and sources
    app                        the application: config, sources, runtime, sinks
    evaluation | sim_fixtures  scoring against ground truth | the simulator and the fake autopilot
    mavlink_bridge             the link to the autopilot and its telemetry files
    perception                 the per-frame stages and their types
    common                     strict config model, YAML loading, errors, argparse parsers

grimp reads every ``import`` statement, lazy ones inside functions included. Modules loaded by name
(``importlib.import_module``, as ``eyeinsky train`` does for ``training``) are invisible to it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]

# Each layer is a tuple of sibling groups; each group a tuple of module prefixes.
LAYERS: tuple[tuple[tuple[str, ...], ...], ...] = (
    (("app.cli", "app.commands"),),
    (("training",),),
    (("bench",),),
    (("app",),),
    (("evaluation",), ("sim_fixtures",)),
    (("mavlink_bridge",),),
    (("perception",),),
    (("common",),),
)
PACKAGES = tuple(sorted({p for layer in LAYERS for group in layer for p in group if "." not in p}))


def _place(module: str) -> tuple[int, int]:
    """(layer index, sibling index) of a module: its longest matching prefix decides."""
    best: tuple[int, int, int] | None = None
    for li, layer in enumerate(LAYERS):
        for gi, group in enumerate(layer):
            for prefix in group:
                inside = module == prefix or module.startswith(prefix + ".")
                if inside and (best is None or len(prefix) > best[0]):
                    best = (len(prefix), li, gi)
    if best is None:
        raise KeyError(f"{module} is in no layer: add its package to LAYERS")
    return best[1], best[2]


def upward_imports(graph: grimp.ImportGraph) -> list[str]:
    """Every direct import that points up a layer or across to an independent sibling."""
    bad = []
    for importer in sorted(graph.modules):
        if importer.split(".")[0] not in PACKAGES:
            continue
        li, gi = _place(importer)
        for imported in sorted(graph.find_modules_directly_imported_by(importer)):
            if imported.split(".")[0] not in PACKAGES:
                continue
            lj, gj = _place(imported)
            if lj < li or (lj == li and gj != gi):
                lines = graph.get_import_details(importer=importer, imported=imported)
                where = ", ".join(f"line {d['line_number']}" for d in lines) or "?"
                bad.append(f"{importer} imports {imported} ({where})")
    return bad


def import_cycles(graph: grimp.ImportGraph, depth: int | None = None) -> list[list[str]]:
    """Strongly connected components (size > 1) of the import graph.

    ``depth`` collapses modules to their first ``depth`` name parts (packages), so a cycle between two
    subpackages counts even when no two modules import each other.
    """

    def node(m: str) -> str:
        return m if depth is None else ".".join(m.split(".")[:depth])

    edges: dict[str, set[str]] = {}
    for m in graph.modules:
        if m.split(".")[0] not in PACKAGES:
            continue
        edges.setdefault(node(m), set())
        for t in graph.find_modules_directly_imported_by(m):
            if t.split(".")[0] in PACKAGES and node(t) != node(m):
                edges[node(m)].add(node(t))
    # Tarjan's algorithm, iterative (the module graph is a few hundred nodes).
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    comps: list[list[str]] = []
    counter = 0
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on_stack.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    comps.append(sorted(comp))
    return comps


def _build() -> grimp.ImportGraph:
    sys.path.insert(0, str(ROOT))
    try:
        return grimp.build_graph(*PACKAGES, include_external_packages=False, cache_dir=None)
    finally:
        sys.path.remove(str(ROOT))


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    return _build()


def test_every_package_is_in_a_layer(graph: grimp.ImportGraph) -> None:
    tops = {p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file()}
    assert tops == set(PACKAGES), "a new top-level package needs a place in LAYERS"
    for m in graph.modules:
        _place(m)


def test_imports_point_down(graph: grimp.ImportGraph) -> None:
    assert upward_imports(graph) == []


def test_no_import_cycles(graph: grimp.ImportGraph) -> None:
    assert import_cycles(graph) == [], "modules that import each other (directly or round a loop)"
    for depth in (2, 3):
        assert import_cycles(graph, depth) == [], f"packages (depth {depth}) that import each other"


def test_an_upward_import_is_caught() -> None:
    """The check is live: a perception module importing app, or the simulator importing training."""
    g = _build()
    g.add_import(importer="perception.types", imported="app.config", line_number=1, line_contents="x")
    g.add_import(
        importer="sim_fixtures.render", imported="training.detector_data", line_number=2, line_contents="y"
    )
    g.add_import(importer="evaluation.io", imported="sim_fixtures.render", line_number=3, line_contents="z")
    assert upward_imports(g) == [
        "evaluation.io imports sim_fixtures.render (line 3)",
        "perception.types imports app.config (line 1)",
        "sim_fixtures.render imports training.detector_data (line 2)",
    ]


def test_a_cycle_is_caught() -> None:
    g = _build()
    g.add_import(importer="perception.types", imported="perception.tracking.byte")
    assert any("perception.types" in c for c in import_cycles(g))

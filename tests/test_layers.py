"""The layers, read from the code's imports with ``ast``: data flows assets -> houses3k -> scanrl ->
benchmark, all three on the floor ``groundwork``, which imports nothing of the project; inside
houses3k each room imports only its own room and the rooms below it, and no modules import each
other in a circle. Function-local imports count like the others: hiding an import in a function
does not remove the dependency."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("groundwork", "houses3k", "scanrl", "benchmark")   # each may import only those before it

#: houses3k's rooms from the bottom up; a module imports its own room or a lower one. Rooms of
#: one rank do not import each other.
HOUSES3K_RANKS = {
    "version": 0,   # the generator's version
    "release": 1,   # the released dataset's record
    "mesh": 1,      # manifold3d primitives, the assembly, watertight checks, ground truth
    "model": 2,     # ids, vocabulary, materials, design types, the in-memory house
    "design": 3,    # the sampler and the roofline
    "parts": 4,     # one factory per part kind
    "texture": 4,   # atlas, patterns, paints, redesigns
    "render": 5,    # camera, scene, kernels, raster
    "builder": 6,   # build_geometry / build_house
    "export": 7,    # obj, usd, ply, house folders
    "house": 7,     # the deprecated alias of builder
    "dataset": 8,   # generate: the dataset on disk
    "gallery": 8,   # contact sheets
    "reader": 8,    # Dataset: a generated dataset read back
    "shapes": 8,    # non-house solids: families, a shape, a set on disk, its contact sheet
    "qc": 9,        # the texture quality check (re-exports the sets it redesigns)
    "cli": 10, "__init__": 10,
}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1] if len(parts) > 1 else parts
            out[".".join(parts)] = f
    return out


def _imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """The project's modules that ``path`` imports anywhere in it (a name imported from a package
    that is a module of its own counts as that module)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        for name in names:
            while name and name not in modules:
                name = name.rpartition(".")[0]
            if name and name.split(".")[0] in PACKAGES:
                found.add(name)
    return found


@pytest.fixture(scope="module")
def graph():
    modules = _modules()
    return {m: _imports(p, modules) - {m} for m, p in modules.items()}


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_a_package_never_imports_one_above_it(graph):
    bad = [f"{m} imports {t}" for m, ts in graph.items() for t in ts
           if PACKAGES.index(t.split(".")[0]) > PACKAGES.index(m.split(".")[0])]
    assert not bad, bad


def test_the_floor_imports_nothing_of_the_project_and_the_packages_stand_on_it(graph):
    floor = {m: ts for m, ts in graph.items() if m.startswith("groundwork")}
    assert floor and not {t for ts in floor.values() for t in ts if not t.startswith("groundwork")}, floor
    # the floor is used from all three packages, each through its own imports
    users = {m.split(".")[0] for m, ts in graph.items() if any(t.startswith("groundwork") for t in ts)}
    assert users >= {"houses3k", "scanrl", "benchmark"}, users


def test_scanrl_and_benchmark_import_of_houses3k_only_its_public_api(graph):
    """Above the generator, houses3k is its public API (the builders and the reader, the ids,
    the version and the released dataset's record, the camera and scene it renders with, the
    ground truth, the file writers and the structure-from-motion check), not its internals; the
    floor is ``groundwork``."""
    public = {"houses3k", "houses3k.builder", "houses3k.reader", "houses3k.model.ids", "houses3k.version",
              "houses3k.release", "houses3k.render.camera", "houses3k.render.scene", "houses3k.mesh.groundtruth",
              "houses3k.export.obj", "houses3k.export.ply", "houses3k.export.house_files", "houses3k.qc.sfm",
              "houses3k.shapes.shape", "houses3k.shapes.collection", "houses3k.shapes.texture"}
    bad = sorted(f"{m} imports {t}" for m, ts in graph.items() if m.split(".")[0] in ("scanrl", "benchmark")
                 for t in ts if t.startswith("houses3k") and t not in public)
    assert not bad, "\n".join(bad)


def test_every_houses3k_module_is_in_a_ranked_room(graph):
    rooms = {_room(m) for m in graph if m.startswith("houses3k")}
    assert rooms <= set(HOUSES3K_RANKS), f"rooms without a rank: {sorted(rooms - set(HOUSES3K_RANKS))}"


def test_a_houses3k_room_imports_only_itself_and_rooms_below(graph):
    bad = []
    for m, targets in graph.items():
        if not m.startswith("houses3k.") or _room(m) == "__init__":
            continue
        for t in targets:
            if not t.startswith("houses3k"):
                continue
            a, b = _room(m), _room(t)
            if a != b and HOUSES3K_RANKS[b] >= HOUSES3K_RANKS[a]:
                bad.append(f"{m} ({a}, rank {HOUSES3K_RANKS[a]}) imports {t} ({b}, rank {HOUSES3K_RANKS[b]})")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_circles(graph):
    """Tarjan's strongly connected components: any with two or more modules is a circle."""
    index, low, stack, on, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles


def test_the_checker_sees_a_circle_and_a_layer_break():
    # the rules above must be able to fail: a two-module circle and a mesh module importing a part
    fake = {"houses3k.mesh.a": {"houses3k.parts.b"}, "houses3k.parts.b": {"houses3k.mesh.a"}}
    assert HOUSES3K_RANKS[_room("houses3k.parts.b")] > HOUSES3K_RANKS[_room("houses3k.mesh.a")]
    with pytest.raises(AssertionError, match="houses3k.mesh.a"):
        test_no_import_circles(fake)
    with pytest.raises(AssertionError, match="imports houses3k.parts.b"):
        test_a_houses3k_room_imports_only_itself_and_rooms_below(fake)


def test_house_ids_are_built_and_parsed_only_by_the_ids_module():
    """House ids by houses3k/model/ids.py; the shapes' target ids (``..._SET<A-E>`` for a painted
    shape) by houses3k/shapes/shape.py, their own ids module."""
    import re

    hand_made = re.compile(r"""f["'][^"']*BAT\{|_SET\{|split\(["']_SET|index\(["']_["']\)""")
    bad = []
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            if f.relative_to(ROOT).as_posix() in ("houses3k/model/ids.py", "houses3k/shapes/shape.py"):
                continue
            bad += [f"{f.relative_to(ROOT)}:{i}" for i, line in enumerate(f.read_text().splitlines(), 1)
                    if hand_made.search(line)]
    assert not bad, bad


def test_no_function_is_over_60_lines():
    """A function that long holds more than one step: give each its own name."""
    long = []
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(f.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    n = node.end_lineno - node.lineno + 1
                    if n > 60:
                        long.append(f"{f.relative_to(ROOT)}:{node.lineno} {node.name}: {n} lines")
    assert not long, "\n".join(long)

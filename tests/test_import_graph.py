"""ndob's imports point down: no circle among its modules, and the few that point up are listed.

The graph is read from the source with `ast`, not by importing anything: every `import` and
`from ... import` of an ndob module, at module level or inside a function (a lazy import
still ties the two modules logically), and every value of a dict that names an ndob module
(the `_LAZY` tables of the package faces, which `importlib` follows). Imports under
`if TYPE_CHECKING:` are for annotations only and are left out. `from ndob.a import b` is an
edge to `ndob.a.b` when that is a module, else to `ndob.a`.

`LAYERS` lists the layers from the bottom up; a module belongs to the layer of its longest
matching pattern (`pkg.*` is `pkg` and everything under it). An import from a lower layer to
a higher one is *upward*: each is listed in `UPWARD` with its reason and carries the comment
`# upward import: <reason>` on its line or the line above.

Run as a script (`python tests/test_import_graph.py`) it prints the figures: modules, edges,
circles and upward imports.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # What everything may import: errors, input checks, the scenario-key rules, the
    # description a component gives of itself, and the one file-writing helper.
    (
        "foundations",
        (
            "ndob.errors",
            "ndob._validate",
            "ndob.fields",
            "ndob.kinds",
            "ndob.units",
            "ndob.io.files",
        ),
    ),
    # Figures drawn from results, which they read by attribute only: every result's
    # `plot()` and every report writer draw through them.
    ("figures", ("ndob.plots.*",)),
    # The contract of every component, and the data types that cross it.
    ("contracts", ("ndob.contracts", "ndob.sample", "ndob.results", "ndob.analysis.metrics")),
    # Compiling kernels, their linear algebra, and maths on plain arrays.
    (
        "compile and maths",
        (
            "ndob.engine.jit",
            "ndob.engine.freshness",
            "ndob.engine.linalg",
            "ndob.engine.layout",
            "ndob.analysis.erratum",
            "ndob.analysis.sampled",
        ),
    ),
    # Each component's numba kernels.
    (
        "component kernels",
        (
            "ndob.models.scara_kernels",
            "ndob.models.planar_kernels",
            "ndob.models.tree_kernels",
            "ndob.disturbances.kernels",
            "ndob.reference_kernels",
            "ndob.controllers.kernels",
            "ndob.controllers.robust_kernels",
            "ndob.observers.kernels",
            "ndob.sensing.kernels",
        ),
    ),
    # The components: one class each, with its Kind.
    (
        "components",
        (
            "ndob.models.*",
            "ndob.disturbances.*",
            "ndob.references",
            "ndob.controllers.*",
            "ndob.observers.*",
            "ndob.sensing.*",
        ),
    ),
    # Packing, composing and running a loop.
    ("engine", ("ndob.engine.*",)),
    # Closed loops, replays of logs, and their analysis.
    (
        "simulation, replay and analysis",
        (
            "ndob.simulation.*",
            "ndob.engine.check",
            "ndob.analysis.*",
            "ndob.logs.log",
            "ndob.logs.replay_spec",
            "ndob.logs.replay_result",
        ),
    ),
    # Every kind by name.
    ("registry", ("ndob.registry",)),
    # Observers over a log, offline and online: they may be given by kind name (the registry).
    ("replay", ("ndob.logs.replay", "ndob.online")),
    # Scenario files (the sensing presets are tables of a scenario file).
    ("scenario", ("ndob.scenario.*", "ndob.sensing.presets")),
    # What reads scenarios, logs and results: reports, comparisons, sweeps, identification.
    # ... and gain tuning, which simulates its recommendations and reads scenarios and logs.
    (
        "tools",
        (
            "ndob.io.*",
            "ndob.compare.*",
            "ndob.sweep.*",
            "ndob.identify.*",
            "ndob.logs.*",
            "ndob.tune.*",
        ),
    ),
    # The command line and the package's face.
    ("entry points", ("ndob", "ndob.__main__", "ndob.cli")),
)

#: (importer, imported): why it may point up.
UPWARD: dict[tuple[str, str], str] = {}

MAX_UPWARD = 5


def module_files() -> dict[str, Path]:
    files = {}
    for path in sorted((SRC / "ndob").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        files[".".join(parts)] = path
    return files


def _dict_values(tree: ast.Module) -> set[int]:
    return {id(v) for node in ast.walk(tree) if isinstance(node, ast.Dict) for v in node.values}


def _type_checking_only(tree: ast.Module) -> set[int]:
    """Ids of import nodes under `if TYPE_CHECKING:`."""
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                ids.update(id(n) for n in ast.walk(child))
    return ids


def imports_of(path: Path, modules: dict[str, Path]) -> Iterator[tuple[str, int]]:
    """(imported ndob module, line) for every import of `path` that counts (module docs)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_only(tree)
    values = _dict_values(tree)
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "ndob":
                    yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}:{node.lineno}: ndob uses absolute imports"
            if node.module and node.module.split(".")[0] == "ndob":
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    yield (sub if sub in modules else node.module), node.lineno
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and node.value in modules
            and id(node) in values
        ):
            yield node.value, node.lineno


def graph() -> tuple[dict[str, Path], dict[str, dict[str, int]]]:
    """The modules and, for each, the ndob modules it imports (with the first line)."""
    modules = module_files()
    edges: dict[str, dict[str, int]] = {m: {} for m in modules}
    for module, path in modules.items():
        for target, line in imports_of(path, modules):
            assert target in modules, f"{path}:{line}: {target} is not a module of ndob"
            if target != module:
                edges[module].setdefault(target, line)
    return modules, edges


def layer_of(module: str) -> int:
    best, best_len = -1, -1
    for index, (_, patterns) in enumerate(LAYERS):
        for pattern in patterns:
            if pattern.endswith(".*"):
                stem = pattern[:-2]
                hit = module == stem or module.startswith(stem + ".")
                length = len(stem)
            else:
                hit = module == pattern
                length = len(pattern) + 1  # an exact name beats a pattern of the same stem
            if hit and length > best_len:
                best, best_len = index, length
    return best


def circles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(edges)))
    try:
        for v in edges:
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return found


def upward(edges: dict[str, dict[str, int]]) -> dict[tuple[str, str], int]:
    """(importer, imported) -> line, for every import from a lower layer to a higher one."""
    return {
        (a, b): line
        for a, targets in edges.items()
        for b, line in targets.items()
        if layer_of(b) > layer_of(a)
    }


def test_every_module_has_a_layer() -> None:
    modules, _ = graph()
    assert [m for m in modules if layer_of(m) < 0] == []


def test_no_circle_among_modules() -> None:
    _, edges = graph()
    assert circles(edges) == []


def test_upward_imports_are_few_and_each_has_its_reason() -> None:
    modules, edges = graph()
    found = upward(edges)
    assert len(UPWARD) <= MAX_UPWARD
    assert sorted(found) == sorted(UPWARD), "an upward import: remove it, or list its reason"
    for (importer, imported), line in found.items():
        lines = modules[importer].read_text(encoding="utf-8").splitlines()
        near = lines[max(0, line - 2) : line]
        assert any("# upward import:" in text for text in near), (importer, imported, line)


def test_the_bottom_imports_no_component() -> None:
    """What a component imports to describe itself loads no component and no registry."""
    code = (
        "import sys; import ndob.contracts, ndob.fields, ndob.kinds; "
        "print(' '.join(m for m in sys.modules if m.split('.')[0] == 'ndob'))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=SRC
    )
    loaded = set(out.stdout.split())
    assert loaded <= {"ndob", "ndob.errors", "ndob._validate", "ndob.fields", "ndob.kinds",
                      "ndob.contracts"}, loaded  # fmt: skip


if __name__ == "__main__":
    modules, edges = graph()
    found = upward(edges)
    print(f"{len(modules)} modules, {sum(map(len, edges.values()))} import edges")
    for circle in circles(edges):
        print(f"circle of {len(circle)}: {', '.join(circle)}")
    print(f"{len(found)} upward imports")
    for (a, b), line in sorted(found.items()):
        print(f"  {a}:{line} -> {b}  ({LAYERS[layer_of(a)][0]} -> {LAYERS[layer_of(b)][0]})")

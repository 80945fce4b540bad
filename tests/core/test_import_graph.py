"""The engine's module graph has no import circles (issue 42), read from the source: every
`import engine.x` and `from engine.x import y` of every module, at the top and inside functions
alike; a package's __init__ counts as the package, and `from package import module` as an
import of that module (as import-graph tools read it). Physics modules do not import the compile
machinery (engine.core.kernels): their kernels register with engine.core.kernel_registry."""
import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
ENGINE = ROOT / "engine"


def _module(path):
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _graph():
    modules = {_module(p): p for p in ENGINE.rglob("*.py")}
    graph = {m: set() for m in modules}
    for m, p in modules.items():
        for node in ast.walk(ast.parse(p.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                # `from engine.fluid import rules` names the module engine.fluid.rules; `from
                # engine.fluid.grid import Grid`, the module engine.fluid.grid
                subs = [f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in modules]
                names = subs if len(subs) == len(node.names) else [node.module] + subs
            for n in names:
                if n in modules and n != m:
                    graph[m].add(n)
    return graph


def _cycles(graph):
    """Every strongly connected component of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_engine_has_no_import_circles():
    graph = _graph()
    assert len(graph) > 30
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_physics_modules_do_not_import_the_compile_machinery():
    graph = _graph()
    physics = [m for m in graph if m.split(".")[1:2] in (["fluid"], ["boundaries"], ["rods"], ["observables"])]
    assert physics
    assert [m for m in physics if "engine.core.kernels" in graph[m]] == []


def test_no_operation_reaches_into_the_simulation():
    """Operations own their state and read the simulation's public state only: no module of the
    engine but the simulation's own names a private attribute of `sim` (the name every operation
    gives the simulation it runs on). The rods' shared state is engine.rods.coupling_state."""
    import re
    pattern = re.compile(r"\bsim\._[a-zA-Z]")
    offenders = []
    for p in ENGINE.rglob("*.py"):
        if p.name == "simulation.py":
            continue
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
    # the check can fail: it finds the pattern where it is
    assert pattern.search("x = sim._x[:, 0]") and not pattern.search("x = sim.x_fluid")

"""The house plan (docs/architecture.md): no import cycle among the project's modules, no star
import, the numba kernel imported by the batch module only."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("chatter_gym", "baselines", "agents")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


MODULES = _sources()


def _imports(name: str, path: Path):
    """(imported module, line, star) for every import statement at any depth, project modules only."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno, False
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = base[:len(base) - node.level + 1]
                mod = ".".join(stem + ([node.module] if node.module else []))
            else:
                mod = node.module
            for a in node.names:
                sub = f"{mod}.{a.name}"
                yield (sub if sub in MODULES else mod), node.lineno, a.name == "*"


def _graph() -> dict[str, set[str]]:
    g = {m: set() for m in MODULES}
    for m, p in MODULES.items():
        for target, _, _ in _imports(m, p):
            while target and target not in MODULES:  # "import a.b.c" of a non-module attribute path
                target = target.rpartition(".")[0]
            if target and target != m:
                g[m].add(target)
    return g


def _find_cycle(g: dict[str, set[str]]):
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(u):
        state[u] = 1
        stack.append(u)
        for v in sorted(g[u]):
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if v not in state:
                c = visit(v)
                if c:
                    return c
        state[u] = 2
        stack.pop()
        return None

    for u in sorted(g):
        if u not in state:
            c = visit(u)
            if c:
                return c
    return None


def test_the_project_is_found():
    assert {"chatter_gym.sim.batch", "chatter_gym.sim._kernel.driver", "chatter_gym.hb.solver",
            "baselines.oracle", "agents.training"} <= set(MODULES)


def test_no_import_cycle():
    assert _find_cycle(_graph()) is None


def test_cycle_detector_sees_a_cycle():
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_star_import():
    stars = [f"{m}:{line}" for m, p in MODULES.items() for _, line, star in _imports(m, p) if star]
    assert stars == []


#: The kernel's importers: LoopBatch, the only packer and writer of batches, and the compiled shooting,
#: which calls the kernel's single-loop runner from numba (a Python entry cannot be called there) on
#: one loop's rows; it runs the kernel's physics and has none of its own (docs/architecture.md).
KERNEL_IMPORTERS = {"chatter_gym.sim.batch", "chatter_gym.orbits.compiled"}


def test_only_the_batch_module_and_the_compiled_shooting_import_the_kernel():
    users = {m for m, deps in _graph().items() for d in deps
             if d.startswith("chatter_gym.sim._kernel") and not m.startswith("chatter_gym.sim._kernel")}
    assert users == KERNEL_IMPORTERS

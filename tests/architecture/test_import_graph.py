"""The house plan (docs/architecture.md): no import cycle among the project's modules, no star
import, the numba kernel imported by the batch module only, and the command line on the top floor:
no module outside ``chatter_gym.cli`` imports it."""

from pathlib import Path

from chatter_gym.numba_cache import import_graph, imports_of, project_modules

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("chatter_gym", "baselines", "agents")


MODULES = project_modules(ROOT, PACKAGES)


def _imports(name: str, path: Path):
    return imports_of(name, path, MODULES)


def _graph() -> dict[str, set[str]]:
    return import_graph(MODULES)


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
KERNEL_IMPORTERS = {"chatter_gym.sim.batch", "chatter_gym.orbits._compiled.shooting"}


def test_only_the_batch_module_and_the_compiled_shooting_import_the_kernel():
    users = {m for m, deps in _graph().items() for d in deps
             if d.startswith("chatter_gym.sim._kernel") and not m.startswith("chatter_gym.sim._kernel")}
    assert users == KERNEL_IMPORTERS


def test_no_library_module_imports_the_command_line():
    """chatter_gym.cli is the top floor: it imports the library (chatter_gym, baselines, agents);
    nothing there imports it back, so the maths never depends on argparse or a subcommand."""
    users = sorted(f"{m} -> {d}" for m, deps in _graph().items() for d in deps
                   if (d == "chatter_gym.cli" or d.startswith("chatter_gym.cli."))
                   and not (m == "chatter_gym.cli" or m.startswith("chatter_gym.cli.")))
    assert users == []


def test_every_subcommand_module_lives_in_the_cli_package():
    """No second home for a subcommand: no ``cli.py`` or ``__main__.py`` outside chatter_gym/cli."""
    strays = sorted(m for m, p in MODULES.items() if p.name in ("cli.py", "__main__.py")
                    and not m.startswith("chatter_gym.cli"))
    assert strays == []
    assert "agents.train" not in MODULES


def test_no_library_module_imports_a_study():
    """studies/ is the laboratory above the library: a study imports the library, never the reverse
    (import statements at any depth, and module names handed to importlib as strings)."""
    users = sorted(f"{m}:{line} -> {target}" for m, p in MODULES.items() for target, line, _ in _imports(m, p)
                   if target == "studies" or target.startswith("studies."))
    users += sorted(f"{m} (string)" for m, p in MODULES.items() if '"studies.' in p.read_text()
                    or "'studies." in p.read_text())
    assert users == []


def test_every_study_is_a_folder_with_its_readme():
    studies = [d for d in (ROOT / "studies").iterdir() if d.is_dir() and (d / "__init__.py").exists()]
    assert len(studies) >= 3
    assert [d.name for d in studies if not (d / "README.md").exists()] == []

"""Stale numba caches: machine code of a module compiled against another module's older code.

Numba's ``cache=True`` keys a function's cached machine code on the source file that *defines* it,
not on the files of the functions it calls (numba's "Notes on Caching": cache invalidation "fails to
recognize changes in symbols defined in a different file"). Here a caller and its callees often live
in different files (the orbits call the kernel's ``_run_one``, the kernel its ``field`` and ``layout``),
so an edit of a callee, or a ``git pull`` or checkout that changes only the callee, leaves the
caller's cache running the old callee: a silent wrong answer in a working tree (a clean install or
clone has no caches).

:func:`clear_stale` removes every cached overload (``.nbc``) older than a source file its module
imports, directly or through other modules of the package (any import statement, at any depth of
the file), so that numba compiles it afresh; numba tolerates the missing files. It runs when
``chatter_gym`` is imported, and costs one ``stat`` per source file when nothing changed since the
last check (a stamp in the package's ``__pycache__``). ``CHATTER_GYM_NUMBA_CHECK=0`` turns it off.
:func:`announce_compiles` prints one line to stderr when a process first compiles a function of the
package (not when it loads one from the cache): a first run waits minutes, and says so.
Only the caches beside the sources (numba's default) are searched: a ``NUMBA_CACHE_DIR``, or the
user-wide directory numba falls back to for an unwritable install, is left alone.
"""

from __future__ import annotations

import ast
import os
import sys
from collections.abc import Iterator
from pathlib import Path

__all__ = ["project_modules", "imports_of", "import_graph", "import_closure", "stale_caches", "clear_stale",
           "announce_compiles", "COMPILE_SECONDS"]

PACKAGE_DIR = Path(__file__).resolve().parent
STAMP = "numba-sources.stamp"


def project_modules(root: Path, packages) -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file of ``packages`` under ``root``."""
    out = {}
    for pkg in packages:
        for p in sorted((root / pkg).rglob("*.py")):
            parts = list(p.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = p
    return out


def imports_of(name: str, path: Path, modules) -> Iterator[tuple[str, int, bool]]:
    """(imported module, line, star) for every import statement of the module at any depth (function
    bodies too), relative imports resolved; ``from m import x`` names m.x where that is a module."""
    base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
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
                yield (sub if sub in modules else mod), node.lineno, a.name == "*"


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports (an attribute path ``a.b.c`` counts as its module)."""
    g = {m: set() for m in modules}
    for m, p in modules.items():
        for target, _, _ in imports_of(m, p, modules):
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != m:
                g[m].add(target)
    return g


def import_closure(graph: dict[str, set[str]], module: str) -> set[str]:
    """The module and every module it imports, transitively."""
    seen, todo = {module}, [module]
    while todo:
        for v in graph[todo.pop()] - seen:
            seen.add(v)
            todo.append(v)
    return seen


def _cached_module(cache_file: Path) -> str:
    """The module stem of a numba cache file ``<stem>.<function>-<line>.py<ver>[.<k>].nb[ic]``."""
    return cache_file.name.split(".", 1)[0]


def stale_caches(package_dir: Path = PACKAGE_DIR) -> list[Path]:
    """The ``.nbc`` files under ``package_dir`` older than a source file of their module's import closure."""
    caches = sorted(package_dir.rglob("__pycache__/*.nbc"))
    if not caches:  # a clean clone or install: no graph to build
        return []
    modules = project_modules(package_dir.parent, [package_dir.name])
    graph = import_graph(modules)
    by_file = {p.with_suffix(""): m for m, p in modules.items()}
    newest: dict[str, float] = {}
    out = []
    for cache in caches:
        module = by_file.get(cache.parent.parent / _cached_module(cache))
        if module is None:
            continue
        if module not in newest:
            newest[module] = max(modules[m].stat().st_mtime for m in import_closure(graph, module))
        if cache.stat().st_mtime < newest[module]:
            out.append(cache)
    return out


def _newest_source(package_dir: Path) -> float:
    return max(p.stat().st_mtime for p in package_dir.rglob("*.py"))


def clear_stale(package_dir: Path = PACKAGE_DIR) -> int:
    """Remove :func:`stale_caches` (unless no source is newer than the last check's stamp); returns how
    many were removed. OSErrors (an unwritable install, another process removing the same file) are
    not errors here: the worst case is numba's own behaviour."""
    stamp = package_dir / "__pycache__" / STAMP
    try:
        newest = _newest_source(package_dir)
        if stamp.exists() and float(stamp.read_text() or "-inf") >= newest:
            return 0
        removed = 0
        for cache in stale_caches(package_dir):
            try:
                cache.unlink()
                removed += 1
            except FileNotFoundError:
                pass
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(repr(newest))
        os.replace(tmp, stamp)
        return removed
    except (OSError, ValueError, SyntaxError):
        return 0


#: CPU seconds of the first compile of each compiled part from an empty cache, rounded
#: (``benchmarks/bench_cold_start.py`` on a 2-core machine; docs/simulation.md, "Compilation"): the
#: simulator (an env's first step, ``simulate``) and the orbits' own code (at most: the compiled
#: shooting's; the Python shooting compiles a part of it).
COMPILE_SECONDS = {"chatter_gym.orbits": 70, "chatter_gym": 20}
_announced: set = set()


def _compile_notice(module: str) -> str | None:
    """The line to print when ``module`` compiles first in this process (None: not the package's, or said)."""
    if not module.startswith("chatter_gym."):
        return None
    part = next(p for p in COMPILE_SECONDS if module.startswith(p))
    if part in _announced:
        return None
    _announced.add(part)
    what = "the orbit code, once, up to" if part == "chatter_gym.orbits" else "the simulator, once,"
    return f"chatter-gym: compiling {what} about {COMPILE_SECONDS[part]} s of CPU (cached for every later run)"


def announce_compiles() -> None:
    """Install (once per process) the numba listener behind the first-compile line on stderr."""
    if getattr(announce_compiles, "_installed", False):
        return
    from numba.core import event

    class _Notice(event.Listener):
        def on_start(self, ev):
            disp = (ev.data or {}).get("dispatcher")
            line = _compile_notice(getattr(getattr(disp, "py_func", None), "__module__", "") or "")
            if line:
                print(line, file=sys.stderr, flush=True)

        def on_end(self, ev):
            pass

    event.register("numba:compile", _Notice())
    announce_compiles._installed = True

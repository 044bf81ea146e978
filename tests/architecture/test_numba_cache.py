"""Stale numba caches (chatter_gym.numba_cache): a cached overload older than a source file its module
imports, directly or through another module, is found and removed; nothing else is."""

import os

from chatter_gym.numba_cache import (PACKAGE_DIR, STAMP, clear_stale, import_closure, import_graph,
                                     project_modules, stale_caches)


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    files = {"__init__.py": "", "a.py": "from .sub.b import x\n", "sub/__init__.py": "",
             "sub/b.py": "def f():\n    from ..c import y\n", "c.py": "y = 1\n", "d.py": "z = 2\n"}
    for name, text in files.items():
        (pkg / name).write_text(text)
    cache = pkg / "__pycache__"
    cache.mkdir()
    for name in ("a.f-1.py311.1.nbc", "a.f-1.py311.nbi", "d.g-2.py311.1.nbc", "d.g-2.py311.2.nbc"):
        (cache / name).write_text("")
    for p in pkg.rglob("*"):
        if p.is_file():
            os.utime(p, (200, 200) if "__pycache__" in p.parts else (100, 100))
    return pkg


def test_a_callee_edited_after_the_cache_makes_its_importers_caches_stale(tmp_path):
    pkg = _package(tmp_path)
    assert stale_caches(pkg) == []
    os.utime(pkg / "c.py", (300, 300))  # imported by sub.b inside a function, which a imports
    assert [p.name for p in stale_caches(pkg)] == ["a.f-1.py311.1.nbc"]  # the index (.nbi) is left to numba
    assert clear_stale(pkg) == 1
    assert not (pkg / "__pycache__" / "a.f-1.py311.1.nbc").exists()
    assert (pkg / "__pycache__" / "a.f-1.py311.nbi").exists() and (pkg / "__pycache__" / STAMP).exists()
    assert clear_stale(pkg) == 0  # nothing newer than the stamp: the fast path
    os.utime(pkg / "d.py", (400, 400))
    assert clear_stale(pkg) == 2 and stale_caches(pkg) == []


def test_the_orbits_caches_depend_on_the_kernel():
    """The case that motivated it: the compiled orbits call the kernel's _run_one from another file."""
    modules = project_modules(PACKAGE_DIR.parent, ["chatter_gym"])
    closure = import_closure(import_graph(modules), "chatter_gym.orbits._compiled.phase_lock")
    assert {"chatter_gym.sim._kernel.driver", "chatter_gym.sim._kernel.field", "chatter_gym.orbits._compiled.shooting",
            "chatter_gym.orbits._compiled.extrapolation"} <= closure
    # and only them: the Python shooting, the simulator's API and HB are no part of the numba call, so
    # editing them must not recompile it (quantity_values lives apart from levels for this)
    assert not {"chatter_gym.orbits._shooting", "chatter_gym.orbits._levels", "chatter_gym.sim.batch",
                "chatter_gym.hb", "chatter_gym.hb.solver"} & closure

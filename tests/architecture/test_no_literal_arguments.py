"""Compiled code passes no literal ``True``, ``False``, ``None`` or integer to another compiled function
of the package (docs/simulation.md, "Compilation"): numba compiles a callee once more for every
distinct literal argument, so each one costs a first compile seconds (``quasi_newton`` had three
overloads for ``None``, ``True`` and ``False``; passing the numpy scalars ``layout.TRUE``/``FALSE``/
``ONE`` or variables gives one). The allowed literals are the kernel's on purpose: ``None`` as
``_run_one``'s ``generic``, which prunes the generic paths at compile time, and the 3-state loops'
packed-array offsets."""

import ast
from pathlib import Path

import chatter_gym

PACKAGE = Path(chatter_gym.__file__).parent
COMPILED = sorted([*(PACKAGE / "sim" / "_kernel").glob("*.py"), *(PACKAGE / "orbits" / "_compiled").glob("*.py"),
                   PACKAGE / "orbits" / "_start.py"])
#: (callee, literal) pairs the kernel passes on purpose
ALLOWED = {("_run_one", None), ("_step_constants", 3), ("_o_ctrl", 3), ("_o_bu", 3), ("_o_bf", 3), ("_o_c", 3),
           ("_o_dist", 3)}


def _is_njit(fn: ast.FunctionDef) -> bool:
    return any(isinstance(n := (d.func if isinstance(d, ast.Call) else d), ast.Name) and n.id == "njit"
               for d in fn.decorator_list)


def literal_arguments(sources: dict[str, str]) -> list[tuple[str, int, str, object]]:
    """(file, line, callee, literal) of every call from a numba function to a numba function of
    ``sources`` (name -> text) with a literal bool, None or int argument."""
    trees = {name: ast.parse(text) for name, text in sources.items()}
    compiled = {f.name for t in trees.values() for f in ast.walk(t) if isinstance(f, ast.FunctionDef) and _is_njit(f)}
    found = []
    for name, tree in trees.items():
        for fn in ast.walk(tree):
            if not (isinstance(fn, ast.FunctionDef) and _is_njit(fn)):
                continue
            for call in ast.walk(fn):
                if isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id in compiled:
                    for a in [*call.args, *(k.value for k in call.keywords)]:
                        if isinstance(a, ast.Constant) and (a.value is None or isinstance(a.value, (bool, int))):
                            found.append((name, call.lineno, call.func.id, a.value))
    return found


def test_compiled_calls_pass_no_literal_flags():
    found = literal_arguments({str(p.relative_to(PACKAGE)): p.read_text() for p in COMPILED})
    assert [f for f in found if (f[2], f[3]) not in ALLOWED] == []


def test_the_scan_sees_a_literal():
    src = ("from numba import njit\n@njit\ndef f(a, b):\n    return a\n"
           "@njit\ndef g(x):\n    return f(x, True) + f(x, y) + h(x, None)\n")
    assert literal_arguments({"m.py": src}) == [("m.py", 7, "f", True)]

"""The control law is written once in the kernel (sim/_kernel/law.py): no other kernel module reads
a controller gain into arithmetic of its own, and no kernel module reads a packed array by a raw
index (the 3-state coefficients by their ``T_*`` names, the controller columns by ``C_*``)."""

import ast
import re
from pathlib import Path

import chatter_gym.sim._kernel as kernel

KERNEL = Path(kernel.__file__).parent
GAINS = ("C_M", "C_K1", "C_K2", "C_RHO", "T_M", "T_K1", "T_K2", "T_RHO")


def _sources():
    return {p.name: p.read_text() for p in sorted(KERNEL.glob("*.py"))}


def test_only_the_law_module_defines_the_control():
    law = ast.parse(_sources()["law.py"])
    assert {f.name for f in law.body if isinstance(f, ast.FunctionDef)} >= {"control", "integrator_rate",
                                                                              "event_fn", "next_mode"}
    for name, src in _sources().items():
        if name == "law.py":
            continue
        # the law's terms: M r(sigma), k1 s |sigma|^rho, -k2 s
        assert not re.search(r"\b(M|k1|k2)\s*\*\s*(mode|sig)\b", src), name
        assert not re.search(r"-\s*\w*\[[^]]*K2\]", src), name


def test_the_gains_reach_arithmetic_only_through_the_law():
    """A gain column read in a kernel module other than law.py is an argument of a call (to the law),
    never an operand of its own."""
    for name, src in _sources().items():
        if name in ("law.py", "layout.py"):
            continue
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, ast.BinOp):
                for side in (node.left, node.right):
                    if isinstance(side, ast.Subscript):
                        assert not any(isinstance(x, ast.Name) and x.id in GAINS for x in ast.walk(side.slice)), \
                            (name, ast.unparse(node))


def test_no_packed_array_is_read_by_a_raw_index():
    for name, src in _sources().items():
        assert not re.search(r"\bcf\[\d", src), name
        assert not re.search(r"\bP\[1\d\]", src), name
        assert "_ok(" not in src, name

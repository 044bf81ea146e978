"""Small files and functions (docs/architecture.md): files under 300 lines, functions under 80,
except the documented unrolled hot loops listed here."""

import ast

import pytest
from test_import_graph import MODULES

#: Functions allowed over the limit: the kernel's hot loops, unrolled on purpose (a call per stage
#: there costs more than the step; see their docstrings). None is needed today.
LONG_FUNCTIONS_ALLOWED: set[str] = set()
MAX_FUNCTION_LINES, MAX_FILE_LINES = 80, 300


@pytest.mark.parametrize("name", sorted(MODULES))
def test_file_and_function_sizes(name):
    path = MODULES[name]
    text = path.read_text()
    assert text.count("\n") <= MAX_FILE_LINES, f"{path} has {text.count(chr(10))} lines"
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if f"{name}.{node.name}" not in LONG_FUNCTIONS_ALLOWED:
                assert n <= MAX_FUNCTION_LINES, f"{name}.{node.name} has {n} lines"

"""Small files and functions in the library (docs/architecture.md).

The caps apply to the installed library, the packages ``chatter_gym``, ``baselines`` and
``agents``, and never to ``studies/`` (a study is a laboratory notebook, read once, beside the
library) nor to the tests or benchmarks. A file holds at most 500 lines, so that one concept
can read as one file (python-control keeps its describing functions, ``descfcn.py``, whole). A
function holds at most 120 lines: room for one algorithm written out in one piece (SB3's
``PPO.train`` is about that long), never for two; a longer one goes into
:data:`LONG_FUNCTIONS_ALLOWED` with the reason in its docstring.
"""

import ast

import pytest
from test_import_graph import MODULES, PACKAGES

#: Functions allowed over the limit: the kernel's hot loops, unrolled on purpose (a call per stage
#: there costs more than the step; see their docstrings). None is needed today.
LONG_FUNCTIONS_ALLOWED: set[str] = set()
MAX_FUNCTION_LINES, MAX_FILE_LINES = 120, 500


def test_the_caps_cover_the_library_and_not_the_studies():
    assert set(PACKAGES) == {"chatter_gym", "baselines", "agents"}
    assert not any(m == "studies" or m.startswith("studies.") for m in MODULES)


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

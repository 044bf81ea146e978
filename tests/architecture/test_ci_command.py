"""CI runs the README's test command (the brief: ``.ci/run`` installs the project and runs it)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _readme_test_command() -> str:
    for line in (ROOT / "README.md").read_text().splitlines():
        if line.rstrip().endswith("# tests"):
            return re.search(r"python -m pytest[^#]*", line).group(0).strip()
    raise AssertionError("README.md has no line ending in '# tests'")


def test_ci_runs_the_readmes_test_command():
    ci = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines() if "pytest" in ln and
          not ln.lstrip().startswith("#")]
    assert ci == [_readme_test_command()]
    assert "-n auto" in ci[0]  # the workers share the fresh clone's compiles out (pytest-xdist, the dev extra)

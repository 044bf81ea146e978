"""The local process pool: spawned workers, and a clear error where they cannot start."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ("from chatter_gym.execution import make_executor\nex = make_executor('local', n_jobs=2)\n"
          "print(ex.map(abs, [(-1,), (-2,)]))\nex.close()\n")


def _run(args, stdin=None):
    return subprocess.run([sys.executable, *args], input=stdin, cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_a_pool_from_a_script_on_stdin_is_refused_by_name(tmp_path):
    # spawned workers re-import the main script by its path; "<stdin>" is none (they died: BrokenProcessPool)
    r = _run(["-"], stdin=SCRIPT)
    assert r.returncode != 0 and "ValueError: n_jobs > 1" in r.stderr and "'<stdin>'" in r.stderr
    assert "BrokenProcessPool" not in r.stderr


def test_a_pool_from_python_c_or_a_file_runs(tmp_path):
    assert _run(["-c", SCRIPT]).stdout.strip() == "[1, 2]"
    f = tmp_path / "job.py"
    f.write_text("if __name__ == '__main__':\n" + "".join("    " + line + "\n" for line in SCRIPT.splitlines()))
    r = _run([str(f)])
    assert r.returncode == 0 and r.stdout.strip() == "[1, 2]", r.stderr

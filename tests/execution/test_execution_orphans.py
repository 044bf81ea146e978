"""A killed driver leaves no process of its local pool behind: the spawned workers (busy in a task)
and multiprocessing's resource tracker end by themselves, and the caller's pipes close."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# The driver: a pool of 2 workers, each stuck in a task that would sleep for 5 min. numba and torch
# are stubbed out in the workers (they re-run this file's top level as __mp_main__): their imports
# cost seconds and have nothing to do with how a worker learns its driver died. With "thread", a
# thread that then ends spawns the workers: Linux's parent-death signal follows the spawning
# thread, so the pool must not ask for it there (the workers would die with the thread), and the
# portable watch alone has to end them.
DRIVER = textwrap.dedent("""
    import os, sys, threading, time, types
    sys.modules["torch"] = None  # `import torch` -> ImportError: run_single_threaded skips it
    sys.modules["numba"] = types.SimpleNamespace(set_num_threads=lambda n: None)

    def busy(pid_dir):
        open(os.path.join(pid_dir, str(os.getpid())), "w").close()
        time.sleep(300)

    if __name__ == "__main__":
        from chatter_gym.execution import make_executor
        ex = make_executor("local", n_jobs=2)
        if sys.argv[2] == "thread":
            t = threading.Thread(target=ex.map, args=(abs, [(-1,), (-2,)]))
            t.start()
            t.join()
        for _ in ex.imap_unordered(busy, [(sys.argv[1],)] * 4):
            pass
""")


def _alive(pid: int) -> bool:
    """Running (a zombie is dead: in a container nobody may reap a re-parented process)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _children(pid: int) -> set[int]:
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.add(int(d.name))
            except (OSError, ValueError, IndexError):
                continue
    return out


def _wait_for(cond, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while not cond():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
@pytest.mark.parametrize(("sig", "spawner"), [(signal.SIGKILL, "main"), (signal.SIGTERM, "main"),
                                             (signal.SIGKILL, "thread")])
def test_workers_and_tracker_end_with_a_killed_driver(tmp_path, sig, spawner):
    script, pid_dir = tmp_path / "driver.py", tmp_path / "pids"
    script.write_text(DRIVER)
    pid_dir.mkdir()
    driver = subprocess.Popen([sys.executable, str(script), str(pid_dir), spawner], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    pool: set[int] = set()
    try:
        assert _wait_for(lambda: len(list(pid_dir.iterdir())) == 2 or driver.poll() is not None, 120), \
            "the workers did not start"
        assert driver.poll() is None, driver.communicate()[1].decode()
        workers = {int(p.name) for p in pid_dir.iterdir()}
        pool = _children(driver.pid)  # the 2 workers and the resource tracker
        assert workers <= pool and len(pool) == 3, (workers, pool)
        os.kill(driver.pid, sig)  # the driver alone: its workers must notice
        driver.wait(timeout=10)
        assert _wait_for(lambda: not any(_alive(p) for p in pool), 10), \
            f"alive 10 s after the driver's {sig.name}: {sorted(p for p in pool if _alive(p))}"
        # nothing else holds the driver's stdout/stderr: a caller reading them to EOF returns
        driver.communicate(timeout=10)
    finally:
        for p in pool | {driver.pid}:  # on a failure, end what this test started, by PID
            if _alive(p):
                os.kill(p, signal.SIGKILL)


def test_a_worker_whose_driver_is_already_gone_exits(tmp_path):
    # the driver can die between spawning a worker and the worker's parent-death request; the
    # initializer then sees another parent and exits at once, before any task
    code = ("import multiprocessing as mp\nfrom chatter_gym.execution import _init_worker\n"
            "r, w = mp.Pipe(duplex=False)\n_init_worker(-1, r, True)\nprint('survived')\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "survived" not in r.stdout, r.stderr


def test_a_worker_exits_when_its_lifeline_closes(tmp_path):
    # the portable watch (no parent-death signal): the worker ends when the driver's pipe closes
    code = ("import multiprocessing as mp, os, time\nfrom chatter_gym.execution import _init_worker\n"
            "r, w = mp.Pipe(duplex=False)\n_init_worker(os.getppid(), r, False)\nw.close()\n"
            "time.sleep(30)\nprint('survived')\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "survived" not in r.stdout, r.stderr

"""The simulator's limits through ``chatter-gym simulate``: thin boundary layers, loops without a
crossover, the step budget and Ctrl-C, step-count overflow, zero and coarse steps, stiff and
near-singular loops, JSON output and list arguments.

Each test runs the command in-process (``main``; the Ctrl-C of a forced run also in a child process,
under a deadline) and asserts the right behaviour: a correct result, or a clear error naming the
parameter."""

import json
import re
import signal
import subprocess
import sys
import time

import pytest

from chatter_gym import FirstOrderSMC, Loop, SuperTwisting, simulate
from chatter_gym.cli import main
from chatter_gym.hb import harmonic_balance
from chatter_gym.sim.budget import MAX_STEPS, StepBudgetError


def _simulate(capsys, *argv):
    rc = main(["simulate", "--json", *argv])
    out, err = capsys.readouterr()
    return rc, (json.loads(out) if rc == 0 else None), err


def test_thin_boundary_layer_gives_the_relay_answer(capsys):
    _, relay, _ = _simulate(capsys, "--controller", "fosmc", "--boundary-layer", "1e-7")
    for eps in ("1e-8", "1e-9", "1e-12"):
        rc, d, _ = _simulate(capsys, "--controller", "fosmc", "--boundary-layer", eps)
        assert rc == 0 and d["steady"] and d["oscillating"] and not d["diverged"]
        assert d["amplitude"] == pytest.approx(relay["amplitude"], rel=1e-6)
        assert d["frequency"] == pytest.approx(97.80, rel=1e-3)
    hb = harmonic_balance(Loop.second_order_actuator(0.01), FirstOrderSMC(1.0)).predicted()
    assert d["amplitude"] == pytest.approx(hb.amplitude, rel=0.05)  # 6.366e-3 by the DF
    rc, _, err = _simulate(capsys, "--controller", "fosmc", "--boundary-layer", "1e-300")
    assert rc == 2 and "boundary_layer" in err


def test_fast_loop_without_crossover_is_refined_automatically(capsys):
    rc, d, _ = _simulate(capsys, "--plant-num", "1000", "--plant-den", "1,0", "--actuator-den", "0.01,1")
    assert rc == 0 and d["steady"] and d["resolved"] and d["steps_per_period"] >= 32
    assert d["amplitude"] == pytest.approx(6.967e-5, rel=1e-3)  # the report's converged dt = 3.14e-5 run
    assert d["frequency"] == pytest.approx(4458.1, rel=1e-3)


def test_runs_beyond_the_budget_are_refused_with_a_way_out(capsys):
    for argv, name in ((["--t-final", "1e12"], "force"), (["--dt", "1e-12"], "dt"),
                       (["--alpha", "1", "--Omega", "1e-6"], "window")):
        t0 = time.perf_counter()
        rc, _, err = _simulate(capsys, *argv)
        assert rc == 2 and name in err and time.perf_counter() - t0 < 10
    with pytest.raises(StepBudgetError, match=re.escape(f"{MAX_STEPS:.0e}")):
        simulate(Loop.second_order_actuator(0.01), SuperTwisting(1.5, 1.1), t_final=1e6)


#: The child of the Ctrl-C test: the signal 1.5 s into main (as a user's Ctrl-C), and on the way out
#: the seconds from the signal to the exit
_SIGINT_CHILD = """
import signal, sys, threading, time
from chatter_gym.cli import main
sent = []
threading.Timer(1.5, lambda: (sent.append(time.perf_counter()), signal.raise_signal(signal.SIGINT))).start()
try:
    rc = main(["simulate", "--json", "--t-final", "1e8", "--force"])
finally:
    print(f"after the signal: {time.perf_counter() - sent[0] if sent else -1.0:.3f} s", file=sys.stderr)
sys.exit(rc)
"""


def test_sigint_stops_a_forced_long_run_promptly():
    """In a child process with a deadline: a run of 1e8 s that missed the signal would otherwise hold
    the suite for hours (a single-process run from an empty cache did once, inside the kernel's
    chunks of _advance_chunked; not reproduced warm, nor in a fresh process: this test's form)."""
    try:
        p = subprocess.run([sys.executable, "-c", _SIGINT_CHILD], capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"simulate ran on for {e.timeout} s after Ctrl-C")
    assert p.returncode == 130 and "interrupted" in p.stderr and p.stdout == "", p.stderr
    after = float(re.search(r"after the signal: (-?[0-9.]+) s", p.stderr).group(1))
    assert 0 <= after < 15  # one kernel call (<= 2e7 steps) after the signal at most


def test_a_ctrl_c_that_a_finalizer_drops_still_stops_the_run(capsys, monkeypatch):
    """The signal handled inside code that drops exceptions (a ``__del__``, a weakref or ctypes
    callback: CPython prints and ignores what they raise) is raised again between kernel calls."""
    import chatter_gym.sim.budget as budget
    from chatter_gym.sim.batch import LoopBatch

    monkeypatch.setattr(budget, "MAX_STEPS_PER_CALL", 20_000)  # many short kernel calls
    calls, advance = [], LoopBatch.advance

    def dropping(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            try:
                signal.raise_signal(signal.SIGINT)  # handled at once, here
            except KeyboardInterrupt:
                pass  # as a finalizer's exception is dropped
        assert len(calls) < 50, "the run went on after Ctrl-C"
        return advance(self, *args, **kwargs)

    monkeypatch.setattr(LoopBatch, "advance", dropping)
    rc = main(["simulate", "--json", "--t-final", "1e8", "--force"])
    out, err = capsys.readouterr()
    assert rc == 130 and "interrupted" in err and out == "" and len(calls) == 3
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


@pytest.mark.parametrize("argv", [["--t-final", "1e18"], ["--dt", "1e-20"], ["--alpha", "1", "--Omega", "1e300"]])
def test_step_count_overflow_is_an_error(capsys, argv):
    rc, _, err = _simulate(capsys, *argv)
    assert rc == 2 and ("steps" in err or "Omega" in err)
    with pytest.raises(ValueError):
        simulate(Loop.second_order_actuator(0.01), SuperTwisting(1.5, 1.1), t_final=1e300)


@pytest.mark.parametrize("argv", [["--dt", "1", "--t-final", "0.5"], ["--dt", "1e300"], ["--t-final", "1e-300"]])
def test_zero_step_runs_are_errors(capsys, argv):
    rc, _, err = _simulate(capsys, *argv)
    assert rc == 2 and ("steps" in err or "dt" in err or "t_final" in err)
    for periods in (0, -1):
        with pytest.raises(ValueError, match="periods"):
            simulate(Loop.second_order_actuator(0.01), SuperTwisting(1.5, 1.1), periods=periods)


def test_coarse_user_dt_is_refused_or_flagged(capsys):
    rc, _, err = _simulate(capsys, "--dt", "0.5", "--t-final", "1")
    assert rc == 2 and "dt" in err
    rc, d, err = _simulate(capsys, "--dt", "0.01", "--t-final", "20")  # 1 step per time constant mu = 0.01
    assert rc == 0 and d["resolved"] is False and "would resolve" in err and d["warnings"]


def test_stiff_relative_degree_one_loop_gets_its_time_scale(capsys):
    rc, d, _ = _simulate(capsys, "--plant-num", "1000", "--plant-den", "1,0")
    assert rc == 0 and d["dt"] <= 1e-3 / 4  # 1000/s has the time scale 1/1000 s, not the fallback 1 s


def test_ideal_sliding_is_not_flagged_diverged(capsys):
    rc, d, _ = _simulate(capsys, "--plant-num", "1000", "--plant-den", "1,0")
    # the STA slides: sigma -> 0, to the discrete real sliding's O(dt^2) (was diverged at t = 0.068
    # with sigma = 1e18 from a sub-step through the next zero); switching inside the steps has no
    # period for the step check to refine for (that ran for hours)
    assert rc == 0 and not d["diverged"] and d["zeno_steps"] > 0 and d["steps_per_period"] is None
    assert d["amplitude"] < 1e-5 and d["dt"] == pytest.approx(3.1416e-5, rel=1e-4)
    rc, half, _ = _simulate(capsys, "--plant-num", "1000", "--plant-den", "1,0", "--dt", repr(d["dt"] / 2),
                            "--t-final", "0.5")
    assert rc == 0 and not half["diverged"]
    assert half["amplitude"] == pytest.approx(d["amplitude"] / 4, rel=0.02)  # 4.165e-6 -> 1.037e-6


def test_near_singular_plant_gets_a_sane_step(capsys):
    rc, d, _ = _simulate(capsys, "--plant-num", "1", "--plant-den", "1,1e-20,0")
    assert rc == 0 and d["dt"] < 0.1  # was 3.1e18


def test_near_singular_plant_behaves_like_its_limit(capsys):
    _, limit, _ = _simulate(capsys, "--plant-num", "1", "--plant-den", "1,0,0")
    rc, d, _ = _simulate(capsys, "--plant-num", "1", "--plant-den", "1,1e-20,0")
    assert rc == 0 and d["diverged"] == limit["diverged"] and d["t_final"] > 0
    # the balancing of 1/(s^2 + 1e-20 s) scales the velocity by 2^66, which no longer moves the
    # divergence test (it was diverged at t = 0): the run is the limit's, to the last bit
    assert d == limit


@pytest.mark.parametrize("den", ["1e300,1", "1e-300,1"])
def test_json_is_complete_or_absent(capsys, den):
    rc = main(["simulate", "--json", "--plant-num", "1", "--plant-den", den])
    out, err = capsys.readouterr()
    assert rc == 2 and out == "" and "den" in err
    rc = main(["design", "--json", "--delta", "1e300"])
    out, err = capsys.readouterr()
    assert rc == 2 and out == "" and "delta" in err


def test_non_finite_values_are_null_with_a_flag(capsys):
    from chatter_gym.cli.options import print_json

    print_json({"amplitude": float("inf"), "nested": {"power": float("nan")}, "ok": 1.0})
    d = json.loads(capsys.readouterr().out)
    assert d == {"amplitude": None, "nested": {"power": None}, "ok": 1.0, "non_finite": ["amplitude", "nested.power"]}


@pytest.mark.parametrize("flag", ["--plant-num", "--actuator-den"])
def test_empty_list_items_are_errors(capsys, flag):
    argv = ["simulate", "--plant-num", "1", "--plant-den", "1,1,1", flag, "1,,1"]
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and flag in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["hb", "--plant-num", "1,,1", "--plant-den", "1,1,1"])

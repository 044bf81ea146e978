"""``chatter-gym orbit`` and the result objects' JSON and figures."""

import json

import pytest

from chatter_gym.cli import main
from chatter_gym.hb.relay_orbit import relay_orbits
from chatter_gym.orbits import orbit
from chatter_gym.params import FirstOrderSMC, Loop


def test_orbit_json_has_the_issue_fields(capsys):
    assert main(["orbit", "--mu", "0.1", "--controller", "fosmc", "--hysteresis", "0.01", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("period", "frequency", "amplitude", "power", "multipliers", "stable"):
        assert k in d
    (s,) = relay_orbits(Loop.second_order_actuator(0.1), 1.0, 0.01).solutions
    assert d["period"] == pytest.approx(s.period, rel=1e-9) and d["stable"] is True
    assert main(["orbit", "--mu", "0.1", "--controller", "fosmc", "--hysteresis", "0.01", "--method", "exact",
                 "--json"]) == 0
    e = json.loads(capsys.readouterr().out)  # the closed form: the same orbit, to rounding
    assert e["period"] == pytest.approx(s.period, rel=1e-12) and e["stable"] is True
    assert main(["orbit", "--mu", "0.1", "--controller", "sta", "--method", "exact"]) == 2
    assert "needs a relay" in capsys.readouterr().err


def test_orbit_compiled_from_the_cli(capsys):
    argv = ["orbit", "--mu", "0.01", "--k1", "4.743", "--k2", "11", "--rtol", "1e-8", "--json"]
    assert main(argv + ["--method", "compiled"]) == 0
    c = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert c["period"] == pytest.approx(s["period"], rel=1e-7) and c["stable"] is True
    assert c["amplitude"] == pytest.approx(s["amplitude"], rel=1e-6)
    assert main(["orbit", "--mu", "0.1", "--controller", "fosmc", "--boundary-layer", "0.01", "--method",
                 "compiled"]) == 2
    assert "boundary layer" in capsys.readouterr().err


def test_orbit_continuation_and_errors(capsys):
    argv = ["orbit", "--plant-num", "1", "--plant-den", "1,2.4,2.8,2.4,1", "--controller", "fosmc",
            "--hysteresis", "1.4", "--continue", "hysteresis", "--to", "1.6", "--max-points", "8", "--ds", "0.1",
            "--json"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert [b["kind"] for b in d["bifurcations"]] == ["fold"]
    assert main(["orbit", "--alpha", "1"]) == 2
    assert "nominal loop" in capsys.readouterr().err
    assert main(["orbit", "--continue", "mu"]) == 2


def test_hb_with_floquet_stability_from_the_cli(capsys):
    """``orbit --hb-floquet``: HB's solutions with ``stable`` from the exact orbit, Loeb's kept beside it."""
    argv = ["orbit", "--mu", "0.1", "--controller", "fosmc", "--hysteresis", "0.01", "--hb-floquet"]
    assert main(argv + ["--json"]) == 0
    (s,) = json.loads(capsys.readouterr().out)["solutions"]
    assert s["stable"] is True and s["loeb_stable"] is True and s["floquet"]["found"] is True
    (exact,) = relay_orbits(Loop.second_order_actuator(0.1), 1.0, 0.01).solutions
    assert s["floquet"]["amplitude"] == pytest.approx(exact.amplitude, rel=1e-9)
    assert main(argv) == 0
    assert "stable by Floquet, stable by Loeb" in capsys.readouterr().out


def test_plots_draw(tmp_path):
    pytest.importorskip("matplotlib")
    o = orbit(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01))
    a0, a1 = o.plot()
    assert len(a0.lines) == 1 and len(a1.lines) == 2

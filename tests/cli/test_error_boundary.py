"""One boundary for errors: every subcommand turns a bad file, bad YAML/JSON, undecodable bytes or an
unwritable output into one ``error:`` line naming the file or flag, exit status 2, no traceback; and it
does so before any work (the work's entry points are replaced by a sentinel that fails the row).

The rows run in this process through :func:`chatter_gym.cli.main.main` (no subprocess): each costs
milliseconds once the parser's modules are imported.
"""

from __future__ import annotations

import errno
import os
import tempfile

import pytest

from chatter_gym.cli.main import SUBCOMMANDS, main

BAD_YAML = "name: [1,\n"
BAD_JSON = '{"name": "x", "studies": [1, '
UNDECODABLE = b"name: \xea\x80\xff\xfe" * 40


class WorkStarted(Exception):
    """Raised by a sentinel in place of a subcommand's work: a row that reaches it checked too late."""


def _sentinel(*args, **kwargs):
    raise WorkStarted("the work started before the bad input was refused")


@pytest.fixture
def files(tmp_path, monkeypatch):
    """The bad inputs, in a fresh working directory (relative paths, as a user types them)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("a regular file\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "bad.yml").write_text(BAD_YAML)
    (tmp_path / "bad.json").write_text(BAD_JSON)
    (tmp_path / "bytes.yml").write_bytes(UNDECODABLE)
    (tmp_path / "bytes.zip").write_bytes(UNDECODABLE)
    (tmp_path / "ok.yml").write_text("name: ok\nstudies: [{name: s, grid: {c1: [1.5]}}]\n")
    (tmp_path / "badvalue.yml").write_text("name: ok\nstudies: [{name: s, grid: {c1: [1.5]}}]\nnope: 1\n")
    for run, config in (("run_yaml", BAD_YAML.encode()), ("run_json", BAD_JSON.encode()),
                        ("run_bytes", UNDECODABLE)):
        (tmp_path / run).mkdir()
        (tmp_path / run / "config.yml").write_bytes(config)
        (tmp_path / run / "model.zip").write_bytes(b"")
    (tmp_path / "tab.yml").write_text("name: ok\n\tstudies: []\n")
    (tmp_path / "tag.yml").write_text("name: !!python/object/apply:os.system ['true']\nstudies: []\n")
    (tmp_path / "dup.yml").write_text("name: ok\nname: again\nstudies: [{name: s, grid: {c1: [1.5]}}]\n")
    (tmp_path / "escape.yml").write_text("name: ../../escaped\nstudies: [{name: s, grid: {c1: [1.5]}}]\n")
    (tmp_path / "absolute.yml").write_text(f"name: {tmp_path / 'abs'}\nstudies: [{{name: s, grid: {{c1: [1.5]}}}}]\n")
    import zipfile

    with zipfile.ZipFile(tmp_path / "foreign.zip", "w") as z:  # a zip, but not a saved model
        z.writestr("data", "{}")
        z.writestr("policy.pth", b"not a torch file" * 8)
    with zipfile.ZipFile(tmp_path / "notjson.zip", "w") as z:
        z.writestr("data", "{not json")
    (tmp_path / "run_ok").mkdir()
    (tmp_path / "run_ok" / "config.yml").write_text("env_id: Chattering-v0\ntimesteps: 64\n")
    return tmp_path


@pytest.fixture
def no_work(monkeypatch):
    """Every subcommand's work replaced by :func:`_sentinel`."""
    import agents.compare
    import agents.multiseed
    import agents.training
    import chatter_gym.cli.evaluate
    import chatter_gym.cli.reproduce
    import chatter_gym.orbits
    import chatter_gym.sweep.runner

    for module, name in ((chatter_gym.cli.evaluate, "evaluate_policies"), (chatter_gym.sweep.runner, "run_sweep"),
                         (agents.training, "train"), (agents.multiseed, "train_seeds"), (agents.compare, "compare"),
                         (chatter_gym.orbits, "orbit"), (chatter_gym.orbits, "continuation"),
                         (chatter_gym.cli.reproduce, "evaluate")):
        monkeypatch.setattr(module, name, _sentinel)


EVAL = ["evaluate", "--policies", "sta_classical", "--conditions", "quick", "--n-jobs", "1", "--no-plot"]
TRAIN = ["train", "--preset", "tiny", "--out", "tr"]

#: (subcommand, argv, what the error line must name). Every subcommand has at least one row.
ROWS = [
    # commands without file arguments: a bad value is still one error line
    ("simulate", ["simulate", "--mu", "-1"], "mu"),
    ("hb", ["hb", "--k1", "-1"], "k1"),
    ("design", ["design", "--Delta", "-1"], "Delta"),
    ("reproduce", ["reproduce", "--table", "IX"], "--table"),
    # orbit: its one output
    ("orbit", ["orbit", "--plot", "afile/o.png"], "--plot"),
    ("orbit", ["orbit", "--plot", "adir"], "--plot"),
    ("orbit", ["orbit", "--plot", "o.notaformat"], "--plot"),
    # sweep: the spec, its outputs
    ("sweep", ["sweep", "missing.yml"], "missing.yml"),
    ("sweep", ["sweep", "adir"], "adir"),
    ("sweep", ["sweep", "bad.yml"], "bad.yml"),
    ("sweep", ["sweep", "bad.json"], "bad.json"),
    ("sweep", ["sweep", "bytes.yml"], "bytes.yml"),
    ("sweep", ["sweep", "badvalue.yml"], "badvalue.yml"),
    ("sweep", ["sweep", "tab.yml"], "tab.yml"),
    ("sweep", ["sweep", "tag.yml"], "tag.yml"),
    ("sweep", ["sweep", "dup.yml"], "dup.yml"),
    ("sweep", ["sweep", "escape.yml"], "name"),  # G15: a spec's name never leaves runs/sweep/
    ("sweep", ["sweep", "absolute.yml"], "name"),
    ("sweep", ["sweep", "ok.yml", "--out", "sw", "--limit", "-1"], "--limit"),
    ("sweep", ["sweep", "ok.yml", "--out", "sw", "--address", "auto"], "--address"),
    ("sweep", ["sweep", "ok.yml", "--out", "afile/sub"], "--out"),
    ("sweep", ["sweep", "ok.yml", "--out", "afile"], "--out"),
    ("sweep", ["sweep", "ok.yml", "--out", "sw", "--oracle-cache", "afile/c"], "--oracle-cache"),
    ("sweep", ["sweep", "ok.yml", "--out", "empty", "--plot-only"], "--plot-only"),
    # evaluate: --model, the outputs, the seed
    ("evaluate", [*EVAL, "--model", "missing.zip"], "--model"),
    ("evaluate", [*EVAL, "--model", "adir"], "--model"),
    ("evaluate", [*EVAL, "--model", "bytes.zip"], "--model"),
    ("evaluate", [*EVAL, "--model", "foreign.zip"], "--model foreign.zip"),
    ("evaluate", [*EVAL, "--model", "notjson.zip"], "--model notjson.zip"),
    ("evaluate", [*EVAL, "--model", "foreign.zip", "--algo", "NOPE"], "--algo"),
    ("evaluate", [*EVAL, "--out", "afile/sub"], "--out"),
    ("evaluate", [*EVAL, "--out", "ev", "--oracle-cache", "afile/c"], "--oracle-cache"),
    ("evaluate", [*EVAL, "--out", "ev", "--seed", "-1"], "--seed"),
    # train: the YAML options, --resume, --out
    ("train", [*TRAIN, "--hyperparams", "policy_kwargs.net_arch:[32,"], "--hyperparams"),
    ("train", [*TRAIN, "--hyperparams", 'policy_kwargs:{"net_arch": [1,'], "--hyperparams"),
    ("train", [*TRAIN, "--hyperparams", "n_steps:1", "n_steps.x:2"], "--hyperparams"),
    ("train", [*TRAIN, "--env-kwargs", "c2_range:[1.1, 8"], "--env-kwargs"),
    ("train", [*TRAIN, "--env-kwargs", "c2_range:\t["], "--env-kwargs"),
    ("train", [*TRAIN, "--hyperparams", "policy_kwargs:[1]"], "policy_kwargs"),
    ("train", [*TRAIN, "--hyperparams", "learnin_rate:1e-3"], "learnin_rate"),
    ("train", [*TRAIN, "--resume", "missing.zip"], "--resume"),
    ("train", [*TRAIN, "--seeds", "0", "1", "--seed", "3"], "--seeds"),
    ("train", [*TRAIN, "--address", "auto"], "--address"),
    ("train", ["train", "--preset", "tiny", "--out", "afile/sub"], "--out"),
    ("train", ["train", "--preset", "tiny", "--out", "tr", "--seeds", "0", "-1"], "--seeds"),
    # compare: --model (a run directory), its outputs
    ("compare", ["compare", "--no-oracle", "--model", "missing"], "--model"),
    ("compare", ["compare", "--no-oracle", "--model", "afile"], "--model"),
    ("compare", ["compare", "--no-oracle", "--model", "adir"], "--model"),
    ("compare", ["compare", "--no-oracle", "--model", "run_yaml"], "config.yml"),
    ("compare", ["compare", "--no-oracle", "--model", "run_json"], "config.yml"),
    ("compare", ["compare", "--no-oracle", "--model", "run_bytes"], "config.yml"),
    ("compare", ["compare", "--model", "run_ok", "--out", "afile/sub"], "--out"),
    ("compare", ["compare", "--model", "run_ok", "run_ok", "--out", "afile/sub"], "--out"),
    ("compare", ["compare", "--model", "run_ok", "--cache-dir", "afile/c"], "--cache-dir"),
    # the paired scoring: a bootstrap needs two episodes; its episodes must not meet the oracle's search's
    ("compare", ["compare", "--no-oracle", "--no-plot", "--model", "run_ok", "--scoring", "paired",
                 "--n-episodes", "1"], "--scoring paired"),
    ("compare", ["compare", "--no-oracle", "--no-plot", "--model", "run_ok", "--scoring", "paired",
                 "--seed", "100000"], "--scoring paired"),
    # demo: its outputs, before the training
    ("demo", ["demo", "--preset", "tiny", "--out", "afile/sub"], "--out"),
    ("demo", ["demo", "--preset", "tiny", "--out", "dm", "--cache-dir", "afile/c"], "--cache-dir"),
    ("demo", ["demo", "--preset", "tiny", "--out", "dm", "--seed", "-1"], "--seed"),
    ("demo", ["demo", "--preset", "tiny", "--out", "dm", "--n-jobs", "0"], "--n-jobs"),
]


def _one_error_line(capsys, names: str) -> str:
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    lines = [s for s in err.splitlines() if "error:" in s]
    assert len(lines) == 1, err
    assert names in lines[0], lines[0]
    assert out == ""
    return lines[0]


def test_every_subcommand_has_a_row():
    assert {c.name for c in SUBCOMMANDS} <= {r[0] for r in ROWS}


@pytest.mark.parametrize("command, argv, names", ROWS, ids=[" ".join(r[1]) for r in ROWS])
def test_a_bad_input_is_one_error_line_and_exit_2_before_any_work(command, argv, names, files, no_work, capsys):
    assert main(argv) == 2
    line = _one_error_line(capsys, names)
    assert line.startswith(f"chatter-gym {command}: error: ")


@pytest.mark.parametrize("argv", [["sweep", "ok.yml", "--out", "ro/sw"], [*EVAL, "--out", "ro/ev"],
                                  ["train", "--preset", "tiny", "--out", "ro/tr"], ["orbit", "--plot", "ro/o.png"],
                                  ["demo", "--preset", "tiny", "--out", "ro/dm"]])
def test_a_read_only_output_is_refused_before_any_work(argv, files, no_work, capsys, monkeypatch):
    # root ignores mode bits and a read-only mount needs privileges: the file system's answer is
    # simulated where the check asks it (creating the probe file)
    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    assert main(argv) == 2
    line = _one_error_line(capsys, "ro/")
    assert "not writable" in line and "Read-only file system" in line
    assert not (files / "ro").exists()  # the check leaves the tree as it was


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root ignores mode bits")
def test_a_directory_without_write_permission_is_refused(files, no_work, capsys):
    (files / "locked").mkdir(mode=0o500)
    assert main([*EVAL, "--out", "locked/ev"]) == 2
    assert "not writable" in _one_error_line(capsys, "--out")


def test_the_check_creates_nothing_and_a_writable_output_passes(files, monkeypatch, capsys):
    from chatter_gym.cli.options import check_writable_dir, check_writable_file

    check_writable_dir("--out", "new/deep/dir")
    check_writable_file("--plot", "new2/o.png")
    assert not (files / "new").exists() and not (files / "new2").exists()
    check_writable_dir("--out", "adir")
    assert list((files / "adir").iterdir()) == []  # the probe file is gone


def test_no_orbit_is_an_error_line_with_the_search_s_reason(files, monkeypatch, capsys):
    import chatter_gym.orbits
    from chatter_gym.orbits import NewtonFailed

    def no_orbit(*args, **kwargs):
        raise NewtonFailed("the simulation from x0 does not oscillate: no stable orbit to start from")

    monkeypatch.setattr(chatter_gym.orbits, "orbit", no_orbit)
    assert main(["orbit", "--controller", "fosmc", "--hysteresis", "1.5"]) == 2
    assert "does not oscillate" in _one_error_line(capsys, "orbit: error:")


def test_ray_that_does_not_start_is_an_error_line(files, monkeypatch, capsys):
    import chatter_gym.cli.options
    import chatter_gym.execution

    unavailable = getattr(chatter_gym.execution, "BackendUnavailable", None)
    if unavailable is None:
        pytest.skip("chatter_gym.execution.BackendUnavailable is not there yet")

    def no_ray(*args, **kwargs):
        raise unavailable("Ray did not start (nothing answers at 127.0.0.1:1): retry, or use --backend local")

    monkeypatch.setattr(chatter_gym.cli.options, "make_executor", no_ray)
    assert main(["reproduce", "--table", "I", "--backend", "ray", "--address", "127.0.0.1:1"]) == 2
    assert "--backend local" in _one_error_line(capsys, "Ray did not start")


def test_a_spec_name_that_is_not_one_component_never_names_the_default_out():
    # the CLI's own guard (G15), whatever the spec module accepts as a name
    from chatter_gym.cli.errors import InputError
    from chatter_gym.cli.sweep import _default_out

    assert _default_out("hb-trust").as_posix() == "runs/sweep/hb-trust"
    for name in ("../../x", "..", ".", "/abs/dir", "a/b", "a\\b", "c:x", "", " ", "a\nb"):
        with pytest.raises(InputError, match="give --out DIR"):
            _default_out(name)


def test_a_ray_address_where_nothing_listens_is_an_error_line(files, capsys):
    # the real path: chatter_gym.execution's TCP check before ray.init (no cluster is started)
    pytest.importorskip("ray")
    assert main(["reproduce", "--table", "I", "--backend", "ray", "--address", "127.0.0.1:1"]) == 2
    line = _one_error_line(capsys, "Ray did not start (nothing answers at 127.0.0.1:1")
    assert line.startswith("chatter-gym reproduce: error: ") and "--backend local" in line


def test_a_bug_is_still_a_traceback(files, monkeypatch):
    import chatter_gym.cli.reproduce

    def bug(*args, **kwargs):
        raise KeyError("a bug")

    monkeypatch.setattr(chatter_gym.cli.reproduce, "evaluate", bug)
    with pytest.raises(KeyError):
        main(["reproduce", "--table", "I"])


def test_a_real_saved_model_passes_the_checks_by_file_or_run_directory(tmp_path):
    # the checks refuse bad models only: SB3's own save, given as NAME.zip, NAME or its run directory
    import argparse

    from stable_baselines3 import PPO

    from chatter_gym.cli.evaluate import _policies, model_file
    from chatter_gym.envs.sb3 import make_sb3_vec_env

    run = tmp_path / "run"
    run.mkdir()
    PPO("MlpPolicy", make_sb3_vec_env(1, seed=0, controller="fosmc"), n_steps=8, batch_size=8, seed=0).save(
        run / "model")
    assert model_file(run) == model_file(run / "model") == model_file(run / "model.zip") == run / "model.zip"
    args = argparse.Namespace(policies=None, model=[str(run)], algo="PPO", observation="full", oracle_cache=None)
    (pol,) = _policies(args).values()
    assert (pol.controller, pol.observation) == ("fosmc", "full")  # loaded, and its family inferred


@pytest.mark.parametrize("extra, scoring", [([], "legacy"), (["--scoring", "paired"], "paired")])
def test_compare_passes_its_scoring_and_leaves_seed_and_episodes_to_it(extra, scoring, files, monkeypatch, capsys):
    import agents.compare

    seen = {}

    def record(model_dir, **kwargs):
        seen.update(kwargs)
        raise ValueError("stop here")  # an expected failure: one error line, after the checks passed

    monkeypatch.setattr(agents.compare, "compare", record)
    assert main(["compare", "--no-oracle", "--no-plot", "--model", "run_ok", *extra]) == 2
    assert "stop here" in _one_error_line(capsys, "stop here")
    assert (seen["scoring"], seen["seed"], seen["n_episodes"]) == (scoring, None, None)

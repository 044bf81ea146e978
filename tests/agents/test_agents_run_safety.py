"""Run-directory safety of ``train``/``compare`` (a finished run is never overwritten or mixed, a
checkpoint is complete or absent, a resume appends, user mistakes are clear errors) and the physics
scalars of ``train --tensorboard``."""

import hashlib
import os

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from agents.compare import compare  # noqa: E402
from agents.rundir import RunDirError, atomic_save_model, check_run, latest_checkpoint, saved_timesteps  # noqa: E402
from agents.training import train  # noqa: E402
from chatter_gym.cli import main  # noqa: E402

TINY = dict(preset="tiny", timesteps=256, n_envs=2, hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                                                                 "checkpoint_freq": 128, "eval_freq": 128})
TINY_ARGS = ["--preset", "tiny", "--timesteps", "256", "--n-envs", "2", "--no-progress", "--hyperparams",
             "n_steps:32", "batch_size:32", "n_epochs:1", "checkpoint_freq:128", "eval_freq:128"]


def _digest(d):
    return {str(p.relative_to(d)): hashlib.md5(p.read_bytes()).hexdigest() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run0")
    train(seed=1, out_dir=out, **TINY)
    return out


def test_rerun_into_a_finished_run_is_refused_and_changes_nothing(run, capsys):
    before = _digest(run)
    rc = main(["train", *TINY_ARGS, "--env-kwargs", "controller:sta", "c2_range:[0.25,8]", "--out", str(run)])
    assert rc == 2 and "--out" in capsys.readouterr().err
    assert _digest(run) == before


def test_compare_refuses_a_mixed_directory(run, tmp_path):
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "model.zip").write_bytes((run / "model.zip").read_bytes())  # the old hybrid model ...
    cfg = yaml.safe_load((run / "config.yml").read_text())
    cfg["env_kwargs"] = {"controller": "sta", "c2_range": [0.25, 8]}  # ... beside a new STA config
    (mixed / "config.yml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(RunDirError, match="action_space"):
        compare(mixed, oracle=False, plot=False, conditions=[{"mu": 0.01, "alpha": 1.0, "Omega": 10.0}])
    cfg = yaml.safe_load((run / "config.yml").read_text())
    cfg["timesteps"] = 4096  # a resume to 4096 steps that was killed: the model is the old 256-step one
    (mixed / "config.yml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(RunDirError, match="incomplete"):
        check_run(mixed)


def test_mistyped_resume_is_a_clear_error_before_anything_is_written(run, capsys):
    before = _digest(run)
    rc = main(["train", "--preset", "quick", "--out", str(run), "--resume",
               str(run / "checkpoints" / "ppo_9999_steps.zip")])
    err = capsys.readouterr().err
    assert rc == 2 and "--resume" in err and "ppo_9999_steps.zip" in err and ".zip.zip" not in err
    assert _digest(run) == before
    with pytest.raises(RunDirError, match=r"differ.*n_steps"):  # a resume may not change the run's settings
        train(out_dir=run, resume_from=run, hyperparams={"n_steps": 16})
    assert _digest(run) == before


def test_a_checkpoint_is_complete_or_absent(run, tmp_path, monkeypatch):
    from stable_baselines3 import PPO

    model = PPO.load(run / "model.zip", device="cpu")
    target = tmp_path / "checkpoints" / "ppo_512_steps.zip"

    def killed_mid_write(self, path, *a, **k):
        with open(path, "wb") as f:
            f.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt  # the process dies while writing

    monkeypatch.setattr(PPO, "save", killed_mid_write)
    with pytest.raises(KeyboardInterrupt):
        atomic_save_model(model, target)
    assert not target.exists() and not list(target.parent.glob("*"))
    # a broken zip under a normal name (written by an older version) is skipped, and named on --resume
    monkeypatch.undo()
    good = atomic_save_model(model, tmp_path / "checkpoints" / "ppo_256_steps.zip")
    target.write_bytes((run / "model.zip").read_bytes()[:17283])
    assert saved_timesteps(target) is None and latest_checkpoint(tmp_path) == good
    with pytest.raises(RunDirError, match="not a complete SB3 checkpoint"):
        train(out_dir=tmp_path / "r", resume_from=target, **TINY)


def test_resume_appends_to_the_evaluation_history(run, tmp_path):
    out = tmp_path / "r"
    train(seed=1, out_dir=out, **TINY)  # evaluations at 128, 256
    # continue from the 128-step checkpoint: the 256 entry is redone, the 128 one kept
    train(out_dir=out, resume_from=out / "checkpoints" / "ppo_128_steps.zip", timesteps=512)
    ev = np.load(out / "eval" / "evaluations.npz")
    assert list(ev["timesteps"]) == [128, 256, 384, 512]
    first = np.load(run / "eval" / "evaluations.npz")["results"][0]
    np.testing.assert_array_equal(ev["results"][0], first)  # same seed, same first evaluation
    assert check_run(out)["timesteps"] == 512 and saved_timesteps(out / "model.zip") >= 512


def test_resume_from_a_run_directory_picks_its_newest_checkpoint(tmp_path):
    out = tmp_path / "r"
    train(seed=1, out_dir=out, **TINY)
    # what a SIGKILL during a write leaves behind, in every folder of the run: removed on resume
    stale = [out / "checkpoints" / ".ppo_384_steps.zip.999.tmp", out / "eval" / ".evaluations.999.tmp.npz",
             out / ".config.yml.999.tmp"]
    for p in stale:
        p.write_bytes(b"partial")
    path = train(out_dir=out, resume_from=out, timesteps=384)
    assert saved_timesteps(path) == 384
    assert not any(p.exists() for p in stale)
    assert not list(out.rglob("*.tmp")) and not list(out.rglob(".*"))


@pytest.mark.parametrize("argv, flag", [
    (["compare", "--model", "TMP/typo_dir"], "--model"),
    (["train", "--env-kwargs", "foo:1"], "foo"),
    (["train", "--hyperparams", "n_steps:0"], "n_steps"),
    (["train", "--hyperparams", "batch_size:0"], "batch_size"),
    (["train", "--env", "Bogus-v0"], "--env"),
    (["train", "--out", "TMP/afile/sub"], "--out"),
    (["evaluate", "--oracle-cache", "TMP/afile", "--policies", "oracle"], "--oracle-cache"),
    (["evaluate", "--out", "TMP/afile/sub"], "--out"),
])
def test_user_mistakes_are_clear_errors(argv, flag, tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    argv = [a.replace("TMP", str(tmp_path)) for a in argv]
    if argv[0] == "train" and "--out" not in argv:
        argv += ["--out", str(tmp_path / "new")]
    assert main(argv) == 2
    assert flag in capsys.readouterr().err
    assert not (tmp_path / "new").exists()  # nothing written


@pytest.mark.parametrize("text, match", [("- a\n- b\n", "mapping"), ("a: [1,\n", "not valid YAML")])
def test_compare_names_a_bad_config(tmp_path, text, match, capsys):
    (tmp_path / "config.yml").write_text(text)
    assert main(["compare", "--model", str(tmp_path), "--no-oracle", "--no-plot"]) == 2
    assert match in capsys.readouterr().err


@pytest.mark.parametrize("extra, name", [
    (["--eval-freq", "-1"], "eval_freq"),
    (["--hyperparams", "gamma:2"], "gamma"),
    (["--hyperparams", "policy_kwargs.net_arch:[0]"], "net_arch"),
    (["--timesteps", "1000000000", "--n-envs", "1000000"], "n_envs"),
])
def test_training_arguments_out_of_range_are_refused(extra, name, tmp_path, capsys):
    assert main(["train", "--preset", "tiny", "--out", str(tmp_path / "r"), *extra]) == 2
    err = capsys.readouterr().err
    assert name in err and "must be" in err
    assert not (tmp_path / "r").exists()


def test_tensorboard_logs_the_physics_and_episode_statistics(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = tmp_path / "tb_run"
    train(seed=0, out_dir=out, tensorboard=True, **{**TINY, "hyperparams": {**TINY["hyperparams"], "eval_freq": 0}})
    (events,) = [p for p in (out / "tb").rglob("events.out.tfevents.*")]
    acc = EventAccumulator(str(events.parent))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    physics = {"physics/amplitude_ratio", "physics/power_ratio", "physics/sta_fraction", "physics/reward_amplitude",
               "physics/reward_power", "physics/divergence_rate"}
    assert physics <= tags and {"rollout/ep_rew_mean", "train/value_loss"} <= tags
    for tag in physics:
        values = [e.value for e in acc.Scalars(tag)]
        assert len(values) == 4 and np.all(np.isfinite(values))  # one per rollout (256 / (2 x 32))
    assert all(0 <= e.value <= 1 for e in acc.Scalars("physics/sta_fraction"))
    assert all(e.value > 0 for e in acc.Scalars("physics/amplitude_ratio"))
    assert os.path.getsize(out / "model.zip") > 0

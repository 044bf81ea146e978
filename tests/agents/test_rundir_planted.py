"""A run touches only its own files: a user's files planted around and inside ``--out`` survive
``--overwrite`` and ``--resume`` byte for byte; ``--overwrite``/``--resume`` refuse a non-empty
directory that holds no run; a checkpoint whose zip is valid but whose tensors are garbage is
skipped like a torn one; a checkpoint resumed into a new ``--out`` brings its run's evaluations."""

import io
import json
import shutil
import warnings
import zipfile

import numpy as np
import pytest

from agents.rundir import (
    MANIFEST,
    RunDirError,
    checkpoint_problem,
    clear_run,
    eval_history,
    is_run_temporary,
    latest_checkpoint,
    prepare_out_dir,
    read_manifest,
    run_files,
    run_temporaries,
)

#: A user's files, around and inside a run's folders, several named like temporaries.
USER_FILES = ("compare/my_report.md", "eval/thesis.tex", "tb/x", "deep/sub/.draft.tmp", ".vimrc.tmp~",
              ".data.tmp.csv", "notes.txt", "checkpoints/mine.zip", ".notes.txt.123.tmp", "tb/ppo_1/x.txt",
              "deep/.model.zip.7.tmp")
#: What a run (and ``compare`` into it) writes, and temporaries a killed run leaves.
RUN_OUTPUT = ("model.zip", "config.yml", "args.yml", "command.txt", "train_time.txt", "checkpoints/ppo_128_steps.zip",
              "eval/evaluations.npz", "eval/best_model.zip", "tb/ppo_2/events.out.tfevents.1.host.9.0",
              "compare/compare.json", "compare/compare.md", "compare/gains.png")
RUN_TEMPORARIES = (".model.zip.4242.tmp", ".config.yml.17.tmp", "checkpoints/.ppo_256_steps.zip.99.tmp",
                   "eval/.evaluations.5.tmp.npz", "eval/.best_model.zip.5.tmp")


def _plant(root, names, tag=b"user file "):
    for name in names:
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(tag + name.encode())


def _assert_user_files_intact(root):
    for name in USER_FILES:
        assert (root / name).read_bytes() == b"user file " + name.encode(), name


def _sb3_like_zip(path, steps, policy=None):
    """A zip with SB3's members: ``data`` (JSON with num_timesteps) and loadable or garbage ``.pth``."""
    import torch

    buf = io.BytesIO()
    torch.save({"w": torch.zeros(2)}, buf)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("data", json.dumps({"num_timesteps": steps}))
        z.writestr("policy.pth", buf.getvalue() if policy is None else policy)
        z.writestr("pytorch_variables.pth", buf.getvalue())
    return path


def _with_garbage_policy(path):
    """Rewrite an SB3 zip with garbage in ``policy.pth``: every CRC is right, the tensors do not load."""
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    members["policy.pth"] = b"\x80\x02 not a tensor " * 64
    with zipfile.ZipFile(path, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    assert zipfile.ZipFile(path).testzip() is None


def test_overwrite_removes_only_the_runs_own_files(tmp_path):
    out = tmp_path / "run"
    _plant(out, RUN_OUTPUT, b"run ")
    _plant(out, RUN_TEMPORARIES, b"partial ")
    (out / MANIFEST).write_text(json.dumps({"chatter_gym_run": 1, "files": ["model.zip"],
                                            "dirs": ["checkpoints", "eval", "tb", "compare"]}))
    _plant(out, USER_FILES)
    _plant(tmp_path, ["beside.txt", ".beside.tmp"])  # around the output, too
    assert prepare_out_dir(out, resume=False, overwrite=True) == out
    kept = clear_run(out)
    _assert_user_files_intact(out)
    assert (tmp_path / "beside.txt").is_file() and (tmp_path / ".beside.tmp").is_file()
    for name in (*RUN_OUTPUT, *RUN_TEMPORARIES, MANIFEST):
        assert not (out / name).exists(), name
    # the run's folders that hold a user's file stay (and are named for the next run); its empty tb/ppo_2 goes
    assert sorted(kept) == ["checkpoints", "compare", "eval", "tb"] and not (out / "tb" / "ppo_2").exists()
    remaining = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert remaining == sorted(USER_FILES)


def test_a_run_created_folder_goes_when_empty_and_a_users_empty_folder_stays(tmp_path):
    out = tmp_path / "run"
    _plant(out, ("model.zip", "config.yml", "checkpoints/ppo_8_steps.zip", "eval/evaluations.npz"), b"run ")
    (out / "compare").mkdir()  # the user's empty folder, there before the run (not in the manifest)
    (out / MANIFEST).write_text(json.dumps({"chatter_gym_run": 1, "files": [], "dirs": ["checkpoints", "eval"]}))
    assert clear_run(out) == []
    assert sorted(p.name for p in out.iterdir()) == ["compare"]


@pytest.mark.parametrize("resume, overwrite, flag", [(False, True, "--overwrite"), (True, False, "--resume"),
                                                     (False, False, "new or empty --out")])
def test_a_non_empty_directory_without_a_run_is_refused(tmp_path, resume, overwrite, flag):
    out = tmp_path / "mine"
    _plant(out, USER_FILES)
    with pytest.raises(RunDirError, match="holds no training run") as e:
        prepare_out_dir(out, resume=resume, overwrite=overwrite)
    assert "--out" in str(e.value) and str(out) in str(e.value) and flag in str(e.value)
    _assert_user_files_intact(out)
    # an empty or absent --out, or one with only a killed run's temporaries, is fine for all three
    (tmp_path / "empty").mkdir()
    _plant(tmp_path / "killed", [".config.yml.77.tmp"])
    for empty in (tmp_path / "absent", tmp_path / "empty", tmp_path / "killed"):
        assert prepare_out_dir(empty, resume=resume, overwrite=overwrite) == empty


def test_overwrite_through_the_cli_names_out_and_writes_nothing(tmp_path, capsys):
    from chatter_gym.cli import main

    out = tmp_path / "d"
    _plant(out, USER_FILES)
    before = sorted(out.rglob("*"))
    rc = main(["train", "--preset", "tiny", "--timesteps", "256", "--eval-freq", "0", "--out", str(out),
               "--overwrite", "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--out" in err and "holds no training run" in err
    assert sorted(out.rglob("*")) == before
    _assert_user_files_intact(out)


@pytest.mark.parametrize("rel, ours", [
    (".model.zip.4242.tmp", True), (".run.json.3.tmp", True), ("checkpoints/.ppo_256_steps.zip.1.tmp", True),
    ("eval/.evaluations.12.tmp.npz", True), ("eval/.best_model.zip.12.tmp", True),
    (".draft.tmp", False), (".vimrc.tmp~", False), (".data.tmp.csv", False), (".notes.txt.123.tmp", False),
    ("deep/sub/.model.zip.7.tmp", False), (".model.zip.tmp", False), (".model.zip.x1.tmp", False),
    ("checkpoints/.mine.zip.1.tmp", False), ("tb/.model.zip.1.tmp", False), ("eval/.evaluations.tmp.npz", False),
])
def test_only_the_projects_own_temporaries_are_temporaries(rel, ours, tmp_path):
    assert is_run_temporary(rel) is ours
    _plant(tmp_path, [rel])
    assert [p.relative_to(tmp_path).as_posix() for p in run_temporaries(tmp_path)] == ([rel] if ours else [])


def test_a_hand_edited_manifest_cannot_widen_what_is_removed(tmp_path):
    out = tmp_path / "run"
    _plant(out, ("config.yml", "notes.txt"))
    (out / MANIFEST).write_text(json.dumps({"chatter_gym_run": 1,
                                            "files": ["notes.txt", "../x", "/etc/passwd", "config.yml"],
                                            "dirs": ["deep", "..", "eval"]}))
    assert read_manifest(out) == {"files": ["config.yml"], "dirs": ["eval"]}
    clear_run(out)
    assert (out / "notes.txt").is_file() and not (out / "config.yml").exists()
    (out / MANIFEST).write_text("{not json")
    with pytest.warns(RuntimeWarning, match=r"run directory: ignoring the corrupt entry .*run\.json"):
        assert read_manifest(out) is None


def test_a_symlinked_folder_is_never_entered(tmp_path):
    mine = tmp_path / "my_checkpoints"
    _plant(mine, ["ppo_100_steps.zip"])
    out = tmp_path / "run"
    _plant(out, ["config.yml"])
    (out / "checkpoints").symlink_to(mine, target_is_directory=True)
    assert [p.name for p in run_files(out)] == ["config.yml"]
    clear_run(out)
    assert (mine / "ppo_100_steps.zip").is_file()


def test_a_checkpoint_with_garbage_inside_a_valid_zip_is_skipped_like_a_torn_one(tmp_path):
    good = _sb3_like_zip(tmp_path / "checkpoints" / "ppo_256_steps.zip", 256)
    assert checkpoint_problem(good) is None
    garbage = _sb3_like_zip(tmp_path / "checkpoints" / "ppo_512_steps.zip", 512, policy=b"\x80\x02garbage" * 50)
    torn = tmp_path / "checkpoints" / "ppo_768_steps.zip"
    torn.write_bytes(good.read_bytes()[:200])
    assert zipfile.ZipFile(garbage).testzip() is None  # every CRC is right
    assert "policy.pth does not load" in checkpoint_problem(garbage)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert latest_checkpoint(tmp_path) == good
    messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(messages) == 2
    assert str(torn) in messages[0] and "torn" in messages[0]
    assert str(garbage) in messages[1] and "policy.pth" in messages[1] and "skipping it" in messages[1]


def test_a_bad_evaluation_history_is_named_and_restarts(tmp_path):
    path = tmp_path / "eval" / "evaluations.npz"
    path.parent.mkdir()
    np.savez(path, timesteps=np.array([128, 256, 384]), results=np.arange(6.0).reshape(3, 2),
             ep_lengths=np.full((3, 2), 50))
    assert eval_history(tmp_path, 256) == {"timesteps": [128, 256], "results": [[0.0, 1.0], [2.0, 3.0]],
                                           "ep_lengths": [[50, 50], [50, 50]]}
    for bad, why in ((dict(timesteps=np.array([128, 256]), results=np.zeros((3, 2)), ep_lengths=np.zeros((2, 2))),
                      "one row per timestep"),
                     (dict(timesteps=np.array([128]), results=np.array([[np.nan]]), ep_lengths=np.ones((1, 1))),
                      "NaN"),
                     (None, "BadZipFile|ValueError|OSError")):
        if bad is None:
            path.write_bytes(b"PK\x03\x04 torn")
        else:
            np.savez(path, **bad)
        with pytest.warns(RuntimeWarning, match=rf"run directory: ignoring the corrupt entry .*evaluations\.npz .*({why})"):
            assert eval_history(tmp_path, 10**6) == {"timesteps": [], "results": [], "ep_lengths": []}


# ---- one real training run, then resumes of it ---------------------------------------------------

TINY = dict(preset="tiny", timesteps=256, n_envs=2, hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                                                                 "checkpoint_freq": 128, "eval_freq": 128})


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    pytest.importorskip("stable_baselines3")
    from agents.training import train

    out = tmp_path_factory.mktemp("planted") / "run"
    train(seed=3, out_dir=out, **TINY)  # checkpoints and evaluations at 128 and 256
    return out


def test_the_manifest_lists_what_the_run_wrote(run):
    manifest = json.loads((run / MANIFEST).read_text())
    on_disk = sorted(p.relative_to(run).as_posix() for p in run.rglob("*") if p.is_file())
    assert manifest["files"] == on_disk
    assert set(manifest["dirs"]) == {"checkpoints", "eval", "tb", "compare"}  # none existed before the run


def test_a_checkpoint_resumed_into_a_new_out_brings_its_runs_evaluations(run, tmp_path):
    from agents.training import train

    new = tmp_path / "new"
    train(out_dir=new, resume_from=run / "checkpoints" / "ppo_128_steps.zip", timesteps=256)
    ev, src = np.load(new / "eval" / "evaluations.npz"), np.load(run / "eval" / "evaluations.npz")
    assert list(ev["timesteps"]) == [128, 256]
    np.testing.assert_array_equal(ev["results"][0], src["results"][0])  # the source's evaluation at 128
    assert list(src["timesteps"]) == [128, 256]  # the source run is not touched


def test_resume_in_place_keeps_planted_files_and_skips_a_garbage_checkpoint(run, tmp_path):
    from agents.training import train

    out = tmp_path / "copy"
    shutil.copytree(run, out)
    _with_garbage_policy(out / "checkpoints" / "ppo_256_steps.zip")
    _plant(out, USER_FILES)
    _plant(out, RUN_TEMPORARIES, b"partial ")
    with pytest.warns(RuntimeWarning, match=r"ppo_256_steps\.zip \(its policy\.pth does not load"):
        train(out_dir=out, resume_from=out, timesteps=256)  # from 128, the garbage 256 is redone
    _assert_user_files_intact(out)
    assert not any((out / name).exists() for name in RUN_TEMPORARIES)
    assert checkpoint_problem(out / "checkpoints" / "ppo_256_steps.zip") is None
    assert list(np.load(out / "eval" / "evaluations.npz")["timesteps"]) == [128, 256]
    # and --overwrite of that run removes the run and nothing of the user's
    clear_run(out)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == sorted(USER_FILES)

"""The execution options every parallel subcommand shares (``--backend``, ``--address``, ``--n-jobs``)."""

import argparse

import pytest

from chatter_gym.cli.options import add_execution_args, check_execution_args, check_writable_dir, executor_from_args
from chatter_gym.execution import LocalExecutor


def _parse(argv, n_jobs_default=2):
    p = argparse.ArgumentParser()
    add_execution_args(p, n_jobs_default=n_jobs_default)
    return p.parse_args(argv)


def test_defaults_and_the_executor_they_make():
    args = _parse([], n_jobs_default=1)
    assert (args.backend, args.address, args.n_jobs) == ("local", None, 1)
    with executor_from_args(args) as ex:
        assert isinstance(ex, LocalExecutor) and ex.n_workers == 1


@pytest.mark.parametrize("argv, match", [(["--n-jobs", "0"], "--n-jobs must be >= 1"),
                                         (["--address", "auto"], "--address needs --backend ray")])
def test_inconsistent_options_are_refused_by_name(argv, match):
    with pytest.raises(ValueError, match=match):
        check_execution_args(_parse(argv))


def test_a_directory_argument_under_a_file_is_refused(tmp_path):
    f = tmp_path / "f"
    f.write_text("")
    check_writable_dir("--out", tmp_path / "new" / "dir")
    check_writable_dir("--out", None)
    with pytest.raises(ValueError, match="--out: .* is a file"):
        check_writable_dir("--out", f / "sub")

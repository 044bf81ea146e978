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


def test_read_text_and_parse_yaml_name_the_file_and_position(tmp_path):
    from chatter_gym.cli.options import InputError, load_yaml_file, parse_yaml, read_text

    (tmp_path / "ok.yml").write_text("a: [1, 2]\n")
    assert load_yaml_file(tmp_path / "ok.yml") == {"a": [1, 2]}
    with pytest.raises(InputError, match=r"^spec\.yml: no such file$"):
        read_text(tmp_path / "missing.yml", "spec.yml")
    with pytest.raises(InputError, match="is a directory, not a file"):
        read_text(tmp_path)
    (tmp_path / "b.yml").write_bytes(b"a: \xea\x80\n")
    with pytest.raises(InputError, match=r"b\.yml: not UTF-8 text \(byte 0xea at position 3\)"):
        read_text(tmp_path / "b.yml")
    with pytest.raises(InputError, match=r"^s\.yml: line 2, column 1: "):
        parse_yaml("a: [1,\n", "s.yml")
    with pytest.raises(InputError, match=r"^s\.yml: line 1, column 1: .*python/object"):  # data, never code
        parse_yaml("!!python/object/apply:os.system ['true']", "s.yml")


def test_naming_keeps_bugs_as_they_are():
    from chatter_gym.cli.options import InputError, naming

    with pytest.raises(InputError, match=r"^--x 3: boom$"):
        with naming("--x 3"):
            raise ValueError("boom")
    with pytest.raises(KeyError):  # not an expected error: untouched
        with naming("--x 3"):
            raise KeyError("a bug")


def test_writable_checks_leave_nothing_and_refuse_by_name(tmp_path, monkeypatch):
    from chatter_gym.cli.options import InputError, check_plot_file, check_seed, check_writable_file

    monkeypatch.chdir(tmp_path)
    check_writable_file("--plot", "a/b/o.png")
    check_plot_file("--plot", "c/o.pdf")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError, match=r"--plot: d is a directory; give a file name, e\.g\. d/figure\.png"):
        check_writable_file("--plot", "d")
    with pytest.raises(InputError, match=r"--plot: o\.xyz: matplotlib cannot write \.xyz files; use one of .*\.png"):
        check_plot_file("--plot", "o.xyz")
    check_seed("--seed", 0)
    check_seed("--seed", None)
    with pytest.raises(InputError, match=r"--seed must be an integer >= 0, got -1"):
        check_seed("--seed", -1)


def test_a_ray_address_is_checked_before_any_work():
    from chatter_gym.execution import BackendUnavailable

    with pytest.raises(ValueError, match=r"^--address: address must be 'auto'.*got 'bogus'"):
        check_execution_args(_parse(["--backend", "ray", "--address", "bogus"]))
    with pytest.raises(BackendUnavailable, match=r"nothing answers at 127\.0\.0\.1:1: .*--backend local"):
        check_execution_args(_parse(["--backend", "ray", "--address", "127.0.0.1:1"]))
    check_execution_args(_parse(["--backend", "ray", "--address", "auto"]))  # resolved by Ray itself

"""``import chatter_gym`` is cheap: it registers the env ids and imports nothing heavy; every
exported name still comes on first use."""

import json
import os
import subprocess
import sys

import chatter_gym

PROBE = ("import json, sys, chatter_gym, gymnasium as gym\n"
         "print(json.dumps({'modules': sorted(m for m in sys.modules if m.split('.')[0] == 'chatter_gym'),\n"
         "                  'heavy': sorted(m for m in ('numba', 'scipy', 'torch', 'stable_baselines3') "
         "if m in sys.modules),\n"
         "                  'registered': 'Chattering-v0' in gym.registry}))\n")


def test_import_registers_the_ids_and_loads_no_simulator():
    env = {**os.environ, "CHATTER_GYM_NUMBA_CHECK": "0"}
    out = json.loads(subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True,
                                    env=env).stdout)
    assert out["registered"] and out["heavy"] == []
    assert not [m for m in out["modules"] if m.startswith(("chatter_gym.sim", "chatter_gym.hb", "chatter_gym.orbits"))]
    assert len(out["modules"]) <= 6, out["modules"]


def test_every_exported_name_is_there_on_first_use():
    for name in chatter_gym.__all__:
        assert getattr(chatter_gym, name).__name__ == name
    assert set(chatter_gym.__all__) <= set(dir(chatter_gym))
    assert chatter_gym.sim.simulate is chatter_gym.simulate


#: Modules that load numba, scipy or torch on import: a parser, its help and its errors need none.
HEAVY = ("numba", "scipy", "torch", "stable_baselines3", "ray", "matplotlib", "baselines", "chatter_gym.sim",
         "chatter_gym.hb", "chatter_gym.orbits", "chatter_gym.reproduce", "chatter_gym.sweep.runner")

CLI_PROBE = ("import json, sys\n"
             "from chatter_gym.cli.main import main\n"
             "try:\n"
             "    code = main(json.loads(sys.argv[1]))\n"
             "except SystemExit as e:\n"
             "    code = e.code\n"
             "heavy = {h for h in json.loads(sys.argv[2]) for m in sys.modules if m == h or m.startswith(h + '.')}\n"
             "print(json.dumps({'code': code, 'heavy': sorted(heavy)}))\n")


def _cli_modules(argv):
    env = {**os.environ, "CHATTER_GYM_NUMBA_CHECK": "0", "COLUMNS": "100"}
    run = subprocess.run([sys.executable, "-c", CLI_PROBE, json.dumps(argv), json.dumps(HEAVY)], capture_output=True,
                         text=True, check=True, env=env)
    return json.loads(run.stdout.splitlines()[-1])


def test_help_and_argument_errors_load_nothing_heavy():
    """``chatter-gym --help``, ``COMMAND --help`` and argparse's errors (a misspelled command, an
    unknown option, a bad choice) import no simulator, HB solver, baseline, numba or scipy: the
    parsers read their choices and defaults from chatter_gym.cli.catalog."""
    from chatter_gym.cli.main import SUBCOMMANDS, missing_extra

    without_extra = {f"{c.name} --help" for c in SUBCOMMANDS if missing_extra(c.extra)}  # the extra's message: 2
    calls = [["--help"], *([c.name, "--help"] for c in SUBCOMMANDS), ["simulat"], ["simulate", "--bogus"],
             ["hb", "--constant", "x"], ["reproduce", "--paper"], ["evaluate", "--conditions", "all"]]
    out = {" ".join(argv): _cli_modules(argv) for argv in calls}
    assert {k: v["heavy"] for k, v in out.items() if v["heavy"]} == {}
    assert {k: v["code"] for k, v in out.items()} == {k: 0 if k.endswith("--help") and k not in without_extra else 2
                                                       for k in out}


def test_the_probe_sees_a_heavy_import():
    """The check above can fail: a command that runs imports the simulator."""
    assert "chatter_gym.hb" in _cli_modules(["hb", "--json"])["heavy"]


def test_the_cli_catalog_copies_the_library_values():
    import importlib

    from chatter_gym.cli import catalog
    from chatter_gym.reproduce import registry

    for name, (module, attr) in catalog.SOURCES.items():
        assert getattr(catalog, name) == getattr(importlib.import_module(module), attr), name
    assert set(catalog.SOURCES) | {"PAPER_TABLES", "SOURCES"} == set(catalog.__all__)
    assert catalog.PAPER_TABLES == {k: tuple(dict.fromkeys(c.table for c in registry(k))) for k in catalog.PAPERS}


def test_a_parser_built_for_one_command_lists_every_command_as_the_full_parser_does():
    """main builds only the parser of the command it runs; the others are listed by name and help."""
    from chatter_gym.cli.main import SUBCOMMANDS, build_parser, missing_extra

    full, listed = build_parser(), build_parser(set())
    assert listed.format_help() == full.format_help()
    assert full.built == {c.name for c in SUBCOMMANDS}
    # a command whose extra is missing is "built" as its one-line message
    assert build_parser({"hb"}).built == {"hb"} | {c.name for c in SUBCOMMANDS if missing_extra(c.extra)}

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

"""Shared test setup: a headless matplotlib, one thread for torch, and the ``slow`` marker.

Tests live in folders by package (sim, hb, envs, baselines, agents, reproduce, architecture).
``python -m pytest -q`` runs all of them plus the doctests of the packages (pyproject.toml);
``-m "not slow"`` leaves out the expensive ones while working.
"""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: expensive test (deselect with -m 'not slow')")

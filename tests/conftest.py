"""Shared test setup: a headless matplotlib and one thread for OpenMP (the ``slow`` marker is
declared in pyproject.toml).

Tests live in folders by package (sim, hb, envs, baselines, agents, reproduce, architecture).
``python -m pytest -q`` runs all of them plus the doctests of the packages (pyproject.toml);
``-m "not slow"`` leaves out the expensive ones while working.
"""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")


"""Shared pieces of the fuzz suite: hostile values, a hang guard and a cheap step budget.

The contract every fuzz test checks: a correct result, or a ``ValueError`` / argparse error that
names the parameter; never a traceback from inside, a hang, or invalid JSON."""

import signal

import pytest


class Hang(Exception):
    pass


@pytest.fixture
def no_hang():
    """Fail an example that runs for more than 30 s (SIGALRM; the kernel returns to Python often)."""
    def _raise(*_):
        raise Hang("no answer within 30 s")

    old = signal.signal(signal.SIGALRM, _raise)
    yield lambda: signal.alarm(30)
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.fixture
def cheap_budget(monkeypatch):
    """A step budget of 1e6 steps, so that every accepted simulation in the suite is short; the
    contract is the same (refused beyond the budget, by name)."""
    from chatter_gym.sim import budget

    monkeypatch.setattr(budget, "MAX_STEPS", 1_000_000)
    monkeypatch.setattr(budget, "MAX_STEPS_PER_CALL", 400_000)

"""The orbits' error estimates on random loops (``python -m studies.orbits.estimate_study``): the
stopping rule replayed, and the loops without a balance."""

from chatter_gym.orbits._compiled.phase_lock import SAFETY


def test_the_estimate_study_replays_the_stopping_rule(monkeypatch):
    """``python -m studies.orbits.estimate_study`` on the first eight loops of its first seed: the
    guarded estimate, doubled, bounds every replayed error, at every rtol, within the levels run."""
    from studies.orbits import estimate_study as study

    monkeypatch.setattr(study, "SEEDS", (101,))
    monkeypatch.setattr(study, "PER_SEED", 8)
    tables = study.tables()
    assert len(tables) >= 4
    for rows in tables:
        for rtol in study.RTOLS:
            n, ratio = study.replay(rows, "guarded", SAFETY, rtol)
            assert 4 <= n < study.LEVELS - 1 and ratio <= 1.0, (rtol, n, ratio)


def test_loops_without_a_balance_do_not_chatter():
    """estimate_study's ``unbalanced_check`` on the first eleven loops of its first seed: three have no
    describing-function balance, and the simulation decays on two (PFSM, sliding) and grows on one,
    so the compiled path's NewtonFailed there misses no chattering orbit."""
    from studies.orbits.estimate_study import unbalanced_check

    assert unbalanced_check(101, n=11) == {"decays": 2, "grows": 1, "neither": 0}

"""rescore_diff, ulp_probe and model_diff: two scorings of the same models compared cell by cell and by summary."""

import json

import pytest

from studies.learned_schedules.rescore_diff import cell_differences, main, summary_differences, verdict_flips


def _write(root, seed, learned, rule):
    conds = [{"mu": 0.01 * (i + 1), "alpha": 1.0, "Omega": 10.0, "set": "between",
              "policies": {"learned": {"reward": r}, "sta_hb_amplitude": {"reward": 0.0},
                           "sta_hb_power": {"reward": -1.0}, "mu_star_rule": {"reward": q},
                           "oracle": {"reward": 2.0}}} for i, (r, q) in enumerate(zip(learned, rule))]
    path = root / "A" / f"seed_{seed}" / "compare" / "compare.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"model": f"seed_{seed}", "conditions": conds}))
    return path


def test_a_rescore_is_compared_cell_by_cell_and_by_summary(tmp_path, capsys):
    old, new = tmp_path / "old", tmp_path / "new"
    rule, moved = [0.5, 0.5, 0.5], [0.5, 0.52, 0.5]
    paths_old = [_write(old, s, [1.0, 0.495, 0.2], rule) for s in (0, 1)]
    # the rule's second cell moves from 0.5 to 0.52 and seed 1's learned one from 0.495 to 0.485: both
    # seeds' verdicts there (0.495 >= 0.5 - 0.01) flip
    paths_new = [_write(new, 0, [1.0, 0.495, 0.2], moved), _write(new, 1, [1.0, 0.485, 0.2], moved)]
    pairs = [(f"seed_{s}", json.loads(a.read_text()), json.loads(b.read_text()))
             for s, a, b in zip((0, 1), paths_old, paths_new)]
    cells = cell_differences(pairs)
    assert cells["learned"][0] == pytest.approx(0.01) and "seed_1 mu=0.02" in cells["learned"][1]
    assert cells["baselines"][0] == pytest.approx(0.02) and "mu_star_rule" in cells["baselines"][1]
    assert verdict_flips(pairs) == {"mu_star_rule": 2, "hb_reward_rule": 0}  # both seeds' second cell
    summ = summary_differences(paths_old, paths_new)
    assert summ["mean_reward"][0] == pytest.approx((1.0 + 0.495 + 0.2) / 3)
    assert summ["mean_reward"][1] == pytest.approx((1.0 + (0.495 + 0.485) / 2 + 0.2) / 3)
    assert main([str(old), str(new), "--setting", "A"]) == 0
    assert "verdicts flipped" in capsys.readouterr().out


def test_reports_without_the_hb_designs_are_compared_by_cell_alone(tmp_path, capsys):
    # a ulp probe's reports (paired_*_ulp_*) hold the learned schedule and the verdicts' references only
    old, new = tmp_path / "old", tmp_path / "new"
    for root, r in ((old, 0.5), (new, 0.52)):
        for seed in (0, 1):
            p = _write(root, seed, [1.0], [r])
            d = json.loads(p.read_text())
            for c in d["conditions"]:
                del c["policies"]["sta_hb_amplitude"], c["policies"]["sta_hb_power"]
            p.write_text(json.dumps(d))
    assert main([str(old), str(new), "--setting", "A"]) == 0
    out = capsys.readouterr().out
    assert "largest cell difference, baselines: 0.0200" in out and "no summary: " in out and "sta_hb_amplitude" in out


def test_other_seeds_are_refused(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    _write(old, 0, [1.0], [0.5])
    _write(new, 1, [1.0], [0.5])
    with pytest.raises(ValueError, match="other seeds"):
        main([str(old), str(new), "--setting", "A"])


def test_the_ulp_probe_shifts_every_coefficient_and_restores_the_map():
    import numpy as np

    from studies.learned_schedules.ulp_probe import shifted_coefficients
    from chatter_gym.envs import spaces

    amap = spaces.ActionMap("hybrid")
    a = np.array([0.3, -0.2, 0.1, 0.4], dtype=np.float32)
    base = amap.coefficients(a)
    for ulps in (-2, 1):
        with shifted_coefficients(ulps):
            moved = amap.coefficients(a)
        for k in ("c1", "c2", "m"):
            expect = base[k]
            for _ in range(abs(ulps)):
                expect = np.nextafter(expect, np.inf if ulps > 0 else 0.0)
            assert moved[k] == expect != base[k]
    assert amap.coefficients(a)["c1"] == base["c1"]  # restored


def test_model_diff_counts_equal_tensors_and_the_largest_difference(tmp_path):
    """model_diff on the committed setting-A model against itself and against a copy with one
    parameter moved by 0.25."""
    import io
    import zipfile

    import torch

    from studies.learned_schedules.model_diff import compare_models, policy_tensors

    src = "models/study/A/seed_0/model.zip"
    state = policy_tensors(src)
    first = next(iter(state))
    state[first] = state[first].clone()
    state[first].view(-1)[0] += 0.25
    moved = tmp_path / "moved.zip"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(moved, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == "policy.pth":
                buf = io.BytesIO()
                torch.save(state, buf)
                data = buf.getvalue()
            zout.writestr(item, data)
    n = len(state)
    assert compare_models(src, src) == (n, n, 0.0)
    total, equal, largest = compare_models(src, moved)
    assert (total, equal) == (n, n - 1) and largest == pytest.approx(0.25, rel=1e-6)


def test_a_rescore_without_the_oracle_compares_the_policies_scored_in_both(tmp_path, capsys):
    old, new = tmp_path / "old", tmp_path / "new"
    paths_old = [_write(old, s, [1.0, 0.495], [0.5, 0.5]) for s in (0, 1)]
    paths_new = [_write(new, s, [1.0, 0.495], [0.5, 0.52]) for s in (0, 1)]
    for path in paths_new:  # scored with --no-oracle
        rep = json.loads(path.read_text())
        for c in rep["conditions"]:
            del c["policies"]["oracle"]
        path.write_text(json.dumps(rep))
    pairs = [(f"seed_{s}", json.loads(a.read_text()), json.loads(b.read_text()))
             for s, a, b in zip((0, 1), paths_old, paths_new)]
    assert cell_differences(pairs)["baselines"][0] == pytest.approx(0.02)
    summ = summary_differences(paths_old, paths_new)
    assert "mean_reward" in summ and not any(k.startswith("oracle_share") for k in summ)
    assert main([str(old), str(new), "--setting", "A"]) == 0
    assert "oracle_share" not in capsys.readouterr().out

"""The execution layer on a local Ray (2 CPUs, one instance for the module): the Ray backend gives
the same bits as the local one for evaluate, a sweep, the reproduction and multi-seed training;
a killed worker's task is retried."""

import json
import pickle
import time
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from baselines import OracleBudget, SavedModelPolicy, evaluate_policies, make_baselines  # noqa: E402
from chatter_gym.execution import LocalExecutor, RayExecutor, make_executor  # noqa: E402
from chatter_gym.sweep import parse_spec, run_sweep  # noqa: E402

TINY_ORACLE = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)
SPEC = {"name": "ray-tiny", "compute": ["simulate", "hb"],
        "studies": [{"name": "s", "fixed": {"mu": 0.01, "controller": "sta", "c2": 1.1},
                     "grid": {"disturbed": [False, True], "c1": [1.5, 2.5], "mu_Omega": [0.05, 0.5]}}]}


def _processes_of(session: str) -> list[int]:
    """PIDs whose command line names this Ray session (raylet, GCS, workers), from /proc."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if session in (d / "cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(d.name))
            except OSError:
                continue
    return pids


@pytest.fixture(scope="module")
def ray_cluster():
    ctx = ray.init(address="local", num_cpus=2, include_dashboard=False, object_store_memory=100 * 1024 ** 2,
                   log_to_driver=False)
    session = Path(ctx.address_info["session_dir"]).name
    assert _processes_of(session)  # the probe sees this instance's processes
    try:
        yield
    finally:
        ray.shutdown()  # stops the raylet, the GCS and every worker of this instance
        deadline = time.monotonic() + 20
        while _processes_of(session) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert _processes_of(session) == [], "Ray processes left behind"


def test_backend_validation():
    with pytest.raises(ValueError, match="backend must be"):
        make_executor("dask")
    with pytest.raises(ValueError, match="with backend='ray'"):
        make_executor("local", address="auto")
    with pytest.raises(ValueError, match="n_jobs"):
        make_executor("local", n_jobs=0)


def _evaluate(backend, cache):
    conds = [{"mu": 1e-2, "alpha": 1.0, "Omega": 10.0}, {"mu": 1e-1, "alpha": 1.0, "Omega": 3.0}]
    kw = {"max_episode_steps": 3}
    base = make_baselines(kw, oracle=True, cache_dir=cache, budget=TINY_ORACLE)
    pols = {k: base[k] for k in ("sta_classical", "fosmc", "mu_star_rule", "oracle")}
    # local in-process (n_jobs=1): tests/baselines/test_baselines_evaluate.py shows local processes give the same records
    n_jobs = 1 if backend == "local" else 2
    return evaluate_policies(pols, conds, env_kwargs=kw, n_episodes=2, backend=backend, n_jobs=n_jobs), conds


def test_evaluate_ray_equals_local(ray_cluster, tmp_path):
    local, conds = _evaluate("local", tmp_path / "local")
    remote, _ = _evaluate("ray", tmp_path / "ray")
    assert json.dumps(remote) == json.dumps(local)  # every record, bit for bit
    # the oracle searches ran as Ray tasks; their cache was written here, by the driver
    assert len(list((tmp_path / "ray").glob("oracle-*.json"))) == len(conds)


def test_sweep_ray_equals_local(ray_cluster, tmp_path):
    spec = parse_spec(SPEC)
    a = run_sweep(spec, tmp_path / "local")
    b = run_sweep(spec, tmp_path / "ray", backend="ray")
    assert a["n_computed"] == b["n_computed"] == len(spec.tasks)
    assert (tmp_path / "ray" / "results.csv").read_bytes() == (tmp_path / "local" / "results.csv").read_bytes()


def test_killed_worker_task_is_retried(ray_cluster, tmp_path):
    spec = parse_spec(SPEC)
    victim = spec.tasks[2].params
    marker = tmp_path / "attempts"

    def dies_once(params, compute, oracle_request):  # a closure: Ray ships it by value to the workers
        import os

        from chatter_gym.sweep import sweep_task

        if params == victim:
            with open(marker, "a") as f:
                f.write("x")
            if os.path.getsize(marker) == 1:
                os._exit(1)  # the worker process dies mid-task, as if killed
        return sweep_task(params, compute, oracle_request)

    s = run_sweep(spec, tmp_path / "out", backend="ray", task_fn=dies_once)
    assert marker.read_text() == "xx"  # died once, retried once by Ray (max_retries)
    assert s["n_computed"] == len(spec.tasks) and s["n_missing"] == 0
    rows = json.loads((tmp_path / "out" / "results.json").read_text())["rows"]
    assert len(rows) == len(spec.tasks) and len({r["key"] for r in rows}) == len(rows)


def test_reproduce_ray_equals_inline(ray_cluster):
    from chatter_gym.reproduce import evaluate, registry

    def cells():  # Table II (steady runs) and Table IV's STA rows at mu* and mu_2 (disturbed lim-sup runs)
        return registry("000", ["II"]) + [c for c in registry("000", ["IV"]) if c.row in ("STA mu*", "STA mu_2")]

    inline = [c.to_dict() for c in evaluate(cells())]
    with RayExecutor() as ex:  # two workers: every batch group split in two tasks
        assert ex.n_workers == 2
        remote = [c.to_dict() for c in evaluate(cells(), ex)]
    assert remote == inline


def test_multiseed_train_ray_equals_local(ray_cluster, tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents.multiseed import train_seeds
    from agents.training import load_model

    tiny = dict(preset="tiny", timesteps=64, n_envs=2, eval_freq=0,
                hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "checkpoint_freq": 0})
    with LocalExecutor(1) as ex:
        local = train_seeds([0, 1], out_dir=tmp_path / "local", executor=ex, **tiny)
    remote = train_seeds([0, 1], out_dir=tmp_path / "ray", backend="ray", **tiny)
    params = [[p.detach().numpy() for p in load_model(m.parent)[0].policy.parameters()] for m in local + remote]
    for a, b in ((0, 2), (1, 3)):  # seed 0 local vs Ray, seed 1 local vs Ray
        assert all(np.array_equal(x, y) for x, y in zip(params[a], params[b]))
    assert not all(np.array_equal(x, y) for x, y in zip(params[0], params[1]))  # the seeds differ
    assert (tmp_path / "ray" / "seed_1" / "config.yml").exists()
    # a saved model travels to the workers as bytes: moved away from its path, it still evaluates
    moved = tmp_path / "elsewhere.zip"
    remote[0].rename(moved)
    pol = SavedModelPolicy(moved)
    pickled = pickle.dumps(pol)
    moved.unlink()
    cond, kw = [{"mu": 0.02, "alpha": 1.0, "Omega": 5.0}], {"max_episode_steps": 2}
    by_ray = evaluate_policies({"m": pickle.loads(pickled)}, cond, env_kwargs=kw, backend="ray")
    in_process = evaluate_policies({"m": pickle.loads(pickled)}, cond, env_kwargs=kw)
    assert json.dumps(by_ray) == json.dumps(in_process)

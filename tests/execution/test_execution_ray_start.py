"""A Ray that does not start, or an address where nothing listens, is one BackendUnavailable with a
message that says what to do, raised without waiting on Ray's own retries. No Ray instance starts
here: ``ray.init`` is replaced where it would be called."""

import socket

import pytest

ray = pytest.importorskip("ray")

from chatter_gym import execution  # noqa: E402
from chatter_gym.execution import BackendUnavailable, RayExecutor, make_executor  # noqa: E402


@pytest.fixture
def no_ray_init(monkeypatch):
    calls = []
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", lambda *a, **k: calls.append(k) or pytest.fail("ray.init was called"))
    return calls


@pytest.fixture
def closed_port():
    """A port of this host where nothing listens (bound, so no one else takes it meanwhile)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    try:
        yield s.getsockname()[1]
    finally:
        s.close()


def test_an_address_where_nothing_listens_is_refused_before_ray_init(no_ray_init, closed_port):
    with pytest.raises(BackendUnavailable, match=rf"^Ray did not start \(nothing answers at 127\.0\.0\.1:{closed_port}: "
                                                 r".*\): retry, or use --backend local$"):
        make_executor("ray", address=f"127.0.0.1:{closed_port}")
    with pytest.raises(BackendUnavailable, match=f"nothing answers at 127.0.0.1:{closed_port}"):
        RayExecutor(address=f"ray://127.0.0.1:{closed_port}")
    assert no_ray_init == []


def test_an_address_that_does_not_answer_in_time_says_so(no_ray_init, monkeypatch):
    seen = []

    def times_out(endpoint, timeout):
        seen.append((endpoint, timeout))
        raise TimeoutError("timed out")

    monkeypatch.setattr(socket, "create_connection", times_out)
    with pytest.raises(BackendUnavailable, match=r"nothing answers at 10\.0\.0\.7:10001: no answer within 5 s"):
        make_executor("ray", address="ray://10.0.0.7")  # Ray Client's port when none is given
    assert seen == [(("10.0.0.7", 10001), execution.CONNECT_TIMEOUT)]


@pytest.mark.parametrize("address", ["host:port", "host:0", "host:70000", "ray://:10001"])
def test_an_address_without_a_valid_port_is_bad_input(no_ray_init, address):
    with pytest.raises(ValueError, match="address must be") as e:
        make_executor("ray", address=address)
    assert not isinstance(e.value, BackendUnavailable)


def test_a_failed_start_is_one_clear_error_and_is_cleaned_up(monkeypatch):
    shutdowns = []
    msg = ("The current node timed out during startup. This could happen because some of the raylet "
           "failed to startup or the GCS has become overloaded.\nmore detail")

    def fails(**kwargs):
        assert kwargs["address"] == "local" and kwargs["num_cpus"] == 2
        raise Exception(msg)  # what Ray 2.x raises on a loaded machine

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", fails)
    monkeypatch.setattr(ray, "shutdown", lambda: shutdowns.append(1))
    with pytest.raises(BackendUnavailable) as e:
        make_executor("ray", n_jobs=2)
    first_line = msg.splitlines()[0]
    assert str(e.value) == f"Ray did not start ({first_line}): retry, or use --backend local"
    assert isinstance(e.value.__cause__, Exception) and str(e.value.__cause__) == msg
    assert shutdowns == [1]  # whatever part of the private instance started is stopped


def test_ctrl_c_during_the_start_is_not_swallowed(monkeypatch):
    def interrupted(**kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", interrupted)
    monkeypatch.setattr(ray, "shutdown", lambda: None)
    with pytest.raises(KeyboardInterrupt):
        make_executor("ray", n_jobs=1)

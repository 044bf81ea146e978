import matplotlib

matplotlib.use("Agg")

from chatter_gym.hb import harmonic_balance  # noqa: E402
from chatter_gym.params import Loop, SuperTwisting  # noqa: E402


def test_nyquist_figure_marks_the_solution():
    res = harmonic_balance(((1.0, 1.0), (0.01, 1.01, 1.01, 1.0)), SuperTwisting(0.6, 0.8))
    fig = res.plot()
    ax = fig.axes[0]
    marker = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert len(marker) == 1 and abs(marker[0].get_xdata()[0] - complex(res.W(1j * res.solutions[0].frequency)).real) < 1e-15
    assert harmonic_balance(Loop.second_order_actuator(0.1), SuperTwisting(1.0, 1.0)).plot().axes

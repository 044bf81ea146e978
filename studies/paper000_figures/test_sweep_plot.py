"""The design-sweep figures of paper 000 draw and are written by the study's command."""

import matplotlib

matplotlib.use("Agg")

from studies.paper000_figures import sweep_plot  # noqa: E402


def test_sweep_figures_draw_their_curves():
    assert len(sweep_plot.k1_sweep_plot().axes[0].lines) >= 4
    assert len(sweep_plot.mu_sweep_plot(objective="power").axes) == 3


def test_main_writes_every_figure(tmp_path, capsys):
    sweep_plot.main(["--out", str(tmp_path)])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(sweep_plot.FIGURES)

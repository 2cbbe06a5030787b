"""Figures: one colour per mode in every figure, labelled axes with units, PNGs from a bag."""

import numpy as np
import pytest
from matplotlib import colors
from matplotlib import image as mpimg

from his.cli import main as his_main
from his.mem import MODE_NAMES
from his.plot import MODE_COLOURS, mode_energy_figure, mode_ratio_figure, plot_bag
from his.plot.figures import vehicle_response_figure
from his.plot.style import pyplot
from his.scenarios import run_scenario
from his.scenarios.export import write_run_bag


def test_one_distinct_colour_per_mode():
    assert set(MODE_COLOURS) == set(MODE_NAMES)
    hexes = {colors.to_hex(c) for c in MODE_COLOURS.values()}
    assert len(hexes) == len(MODE_NAMES)


def _synthetic(n=200):
    t = np.linspace(0.01, 2.0, n)
    energy = np.abs(np.sin(np.outer(t, np.arange(1, 8)))) * 100.0
    return t, energy, energy / energy.sum(1, keepdims=True)


@pytest.mark.parametrize('make', ['energy', 'ratio'])
def test_mode_figures_use_the_mode_colours_and_units(make):
    t, energy, ratio = _synthetic()
    fig = (mode_energy_figure(t, energy, energy.sum(1)) if make == 'energy'
           else mode_ratio_figure(t, ratio))
    ax = fig.axes[0]
    data = energy if make == 'energy' else ratio
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    for mode in MODE_NAMES:
        line = lines[mode.replace('_', ' ')]
        assert colors.to_hex(line.get_color()) == colors.to_hex(MODE_COLOURS[mode])
        np.testing.assert_array_equal(line.get_ydata(), data[:, MODE_NAMES.index(mode)])
    assert ax.get_xlabel() == 'time t (s)'
    assert ax.get_ylabel().endswith('(J)' if make == 'energy' else '(-)')
    pyplot().close(fig)


def test_vehicle_response_panels_have_units():
    t = np.linspace(0, 1, 50)
    z = np.zeros_like(t)
    v = dict(v_x=z + 20, a_y=z, yaw_rate=z, roll=z + np.radians(2), pitch=z, steer_angle=z,
             z_s=z, tyre_normal_load=np.full((50, 4), 5000.0))
    fig = vehicle_response_figure(t, v)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert len(labels) == 8 and all('(' in lab and lab.endswith(')') for lab in labels)
    roll_ax = fig.axes[4]
    assert roll_ax.get_lines()[0].get_ydata()[0] == pytest.approx(2.0)   # drawn in deg
    pyplot().close(fig)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('plotbags')
    out = {}
    for model in ('10dof', '7dof'):
        run = run_scenario('pothole_deep_100kmh', dt=2e-3, duration=0.4, model=model)
        write_run_bag(run, root / model)
        out[model] = root / model
    return out


def test_plot_bag_writes_pngs(bags, tmp_path):
    written = plot_bag(bags['10dof'], tmp_path / 'p10')
    assert sorted(p.name for p in written) == ['mode_energy.png', 'mode_ratio.png',
                                              'vehicle_response.png']
    for p in written:
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] > 400 and img.shape[1] > 800
        assert img[..., :3].std() > 0.05                       # not a blank canvas
    # 7-DOF states carry no planar data: no vehicle-response figure
    assert [p.name for p in plot_bag(bags['7dof'], tmp_path / 'p7')] == ['mode_energy.png',
                                                                        'mode_ratio.png']


def test_his_plot_cli(bags, tmp_path, capsys):
    assert his_main(['plot', str(bags['10dof']), '--out', str(tmp_path / 'cli')]) == 0
    assert capsys.readouterr().out.count('.png') == 3
    assert his_main(['plot', str(tmp_path / 'missing')]) == 2             # a clear error


def _legend_clear_of_axes(fig, ax):
    fig.canvas.draw()
    legend = ax.get_legend()
    assert legend is not None
    box = legend.get_window_extent()
    plot_area = ax.get_window_extent()
    # the legend lies right of the plotted area: it covers no trace
    assert box.x0 >= plot_area.x1
    assert box.x1 <= fig.bbox.x1 + 1   # and stays inside the saved figure


@pytest.mark.parametrize('make', ['energy', 'ratio'])
def test_legend_does_not_cover_the_traces(make):
    t, energy, ratio = _synthetic()
    fig = (mode_energy_figure(t, energy, energy.sum(1)) if make == 'energy'
           else mode_ratio_figure(t, ratio))
    _legend_clear_of_axes(fig, fig.axes[0])


def test_analyze_nn_figure_legend_does_not_cover_the_traces(tmp_path, monkeypatch):
    """``his analyze``'s NN ratio figure: NN and MEM traces fill 0..1, legend beside."""
    from types import SimpleNamespace

    from his.analyze import analysis_figures as figures
    t, energy, ratio = _synthetic()
    states = SimpleNamespace(t=t, index=np.arange(len(t)))
    result = SimpleNamespace(energy=energy, ratio=ratio)
    nn = {'t': t, 'ratios': {m: ratio[:, MODE_NAMES.index(m)]
                             for m in ('body_bounce', 'body_pitch', 'body_roll')}}
    seen = []
    plt = pyplot()
    real_savefig = plt.Figure.savefig
    monkeypatch.setattr(plt.Figure, 'savefig',
                        lambda fig, *a, **k: (seen.append(fig), real_savefig(fig, *a, **k)))
    figures.write_figures(tmp_path, {'states': states, 'result': result, 'recorded': None},
                          nn)
    assert len(seen) == 2            # mem_energy, nn_ratios
    for fig in seen:
        _legend_clear_of_axes(fig, fig.axes[0])

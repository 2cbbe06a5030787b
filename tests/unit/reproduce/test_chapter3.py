"""Thesis Chapter 3 findings on the 10-DOF car: trends and orderings, not thesis joules.

Runs use the ``quick`` settings of his.reproduce.chapter3 (2 ms step, shorter runs; the
bumps at 1 ms): RK4
at 2 ms resolves the 14 Hz wheel modes (~36 steps per period); the bump peaks of the
road-relative MEM move by < 7% against 1 ms (the crest of a 14 ms bump is sampled more
coarsely), those of the absolute reading by < 2% (docs/reproduction.md). Thesis
references: Section 3.6.2-3.6.6.
"""

import argparse

import pytest

from his.cli import main as his_main
from his.errors import ParameterError
from his.reproduce import ROW_KEYS, available_topics, check_rows, load_topic
from his.reproduce import chapter3 as ch3

DT = 2e-3


def _by_finding(rows):
    return {r['finding']: r for r in rows}


@pytest.fixture(scope='module')
def bumps():
    # 1 ms here: the road-relative contact peak samples the crest of a 14 ms bump at 50 km/h
    return _by_finding(ch3.bump_study(dt=1e-3, quick=True))


def test_bump_sequence_same_modes_per_impact_at_every_speed(bumps):
    """Finding 1: front impact {body pitch, wheel bounce}, rear {body bounce, wheel pitch}."""
    for v in (20, 30, 50):
        row = bumps[f'1. bump {v} km/h: dominant-mode sequence']
        seq = row['ours'].split(' -> ')
        assert set(seq[:2]) == {'body_pitch', 'wheel_bounce'}
        assert set(seq[2:4]) == {'body_bounce', 'wheel_pitch'}
    assert bumps['1. bump: the sequence is the same at 20, 30 and 50 km/h']['ok']


def test_bump_wheel_bounce_peak_shrinks_with_speed_in_the_absolute_reading(bumps):
    """Finding 2 (peak 2): 2688 > 1522 > 600 J in the thesis; ours within ~25%."""
    row = bumps['2. bump front impact: wheel-bounce peak (J) at 20/30/50 km/h shrinks '
                '[absolute]']
    p = row['ours']
    assert p[0] > p[1] > p[2] and row['ok']
    for ours, thesis in zip(p, ch3.THESIS_PEAK2, strict=True):
        assert ours == pytest.approx(thesis, rel=0.3)
    # the road-relative MEM keeps the tyre deflection over the bump: no such drop
    rel = bumps['2. bump front impact: wheel-bounce peak (J) at 20/30/50 km/h shrinks [MEM]']
    assert rel['ours'][2] > 0.8 * rel['ours'][0]


def test_bump_thesis_peak_1_is_the_road_imposed_energy_at_contact(bumps):
    """Finding 2 (peak 1): 2076 < 2411 < 2600 J in the thesis; the road-relative energy
    while the front wheels are on the bump rises with speed and lies within 10%."""
    row = bumps['2. bump: thesis peak 1 vs our road-relative energy at contact (J), grows '
                'with speed']
    p = row['ours']
    assert p[0] < p[1] < p[2] and row['ok']
    for ours, thesis in zip(p, ch3.THESIS_PEAK1, strict=True):
        assert ours == pytest.approx(thesis, rel=0.1)


@pytest.fixture(scope='module')
def potholes():
    return _by_finding(ch3.pothole_study(dt=DT, quick=True))


def test_potholes_roll_at_front_articulation_at_rear(potholes):
    """Finding 3: roll modes at the front-wheel impact, articulation at the rear one."""
    for name in ('pothole_shallow_100kmh', 'pothole_deep_100kmh'):
        assert potholes[f'3. {name}: roll modes at the front impact, articulation at the '
                        f'rear']['ok']
    deep = potholes['3. deep pothole (a = -80 mm, b = 200 mm): wheel-mode peak barely there '
                    '[absolute]']
    assert deep['ok']


def test_highway_exit_pitch_then_roll():
    """Finding 4: body pitch dominates 0-2 s, body roll takes over after the steer."""
    (row,) = ch3.highway_exit_study(dt=DT, quick=True)
    assert row['ok'], row


def test_fishhook_energy_rises_with_excitation_and_rcf_worst_under_wheel_roll():
    """Finding 5: +84% (body-roll) and +62% (wheel-roll) in the thesis; RCF worst under
    wheel-roll excitation."""
    rows = _by_finding(ch3.fishhook_study(dt=DT, quick=True))
    body = rows['5. fishhook: total mode energy increase with body-roll excitation (%)']
    wheel = rows['5. fishhook: total mode energy increase with wheel-roll excitation (%)']
    assert body['ours'] > 20 and wheel['ours'] > 0
    assert body['ours'] > wheel['ours']                   # as in the thesis (84 > 62)
    rcf = rows['5. fishhook: RCF is worst (lowest) under wheel-roll excitation']
    assert rcf['ok'], rcf['ours']


def test_noise_lowest_near_the_articulation_frequency():
    """Finding 6: the ratio noise is lowest near 15 Hz (articulation 14.1 Hz)."""
    rms = {f: ch3.noise_rms(f, DT, quick=True)[0] for f in (1, 15)}
    assert rms[15] < 0.8 * rms[1]
    assert 0 < rms[15] < 0.1


def test_dispatcher(capsys):
    assert 'chapter3' in available_topics()
    assert load_topic('chapter3') is ch3
    with pytest.raises(ParameterError, match='available'):
        load_topic('chapter9')
    with pytest.raises(ParameterError, match='lacks'):
        check_rows([{'finding': 'x'}], 'chapter3')
    assert his_main(['reproduce', 'chapter9']) == 2
    row = ch3._row('f', 1, 2, 1, True)
    assert tuple(row) == (*ROW_KEYS, 'judged') and row['judged'] == ''
    assert check_rows([{k: '' for k in ROW_KEYS}], 'x')[0]['judged'] == ''
    ns = argparse.Namespace(quick=True, dt=None)
    assert callable(ch3.run) and ns.quick


def test_comparison_figures(tmp_path):
    """``--plots``: the noise sweep figure (cf. Figure 3.17) from the data of a study."""
    from matplotlib import image as mpimg
    ch3.FIGURE_DATA.clear()
    rows = ch3.noise_study(dt=DT, quick=True)
    assert set(ch3.FIGURE_DATA['noise']) == set(ch3.NOISE_FREQS_QUICK) and len(rows) == 2
    (path,) = ch3.write_figures(tmp_path)
    assert path.name == 'noise_rms_vs_frequency.png'
    assert mpimg.imread(path).shape[1] > 600


def test_ok_rows_say_what_is_judged(monkeypatch, capsys):
    """An [ok] beside a thesis number we do not match says that only the trend is judged."""
    import types

    import his.reproduce as reproduce
    rows = [ch3._row('5. fishhook: increase (%)', 84.0, 37.9, -46.1, True,
                     judged=ch3.SIGN_ONLY)]
    fake = types.SimpleNamespace(run=lambda args: rows)
    monkeypatch.setattr(reproduce, 'load_topic', lambda topic: fake)
    assert his_main(['reproduce', 'chapter3']) == 0
    out = capsys.readouterr().out
    assert 'does not say that the numbers agree' in out.splitlines()[0]
    assert '    judged:     only that the energy rises' in out

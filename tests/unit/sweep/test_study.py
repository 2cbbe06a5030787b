"""Study files: validation before any case runs, the case grid and the case keys."""

import pytest

from his.sweep.study import (
    ARCHITECTURES,
    METRICS,
    StudyError,
    case_key,
    load_study,
    perturbation_label,
    study_from_mapping,
)

BASE = {'scenarios': ['bump_30kmh'], 'duration_s': 0.1}


def study(**changes):
    return study_from_mapping({**BASE, **changes}, origin='t.yaml')


@pytest.mark.parametrize('changes, match', [
    ({'scenarios': ['bump_31kmh']}, "scenario 'bump_31kmh' unknown"),
    ({'vehicles': ['no_such_car']}, "'no_such_car' not found"),
    ({'vehicles': ['roll_half_car_table4_1']}, 'needs a full_car set'),
    ({'metrics': ['roll_peak', 'roll_max']}, r"metrics \['roll_max'\] unknown"),
    ({'architectures': ['semi_active']}, r"architectures \['semi_active'\] unknown"),
    ({'perturbations': [{'mass_pct': 150}]}, r'mass_pct = 150 % out of the physical range'),
    ({'perturbations': [{'stiffness_pct': -60}]}, r'stiffness_pct = -60 % out of'),
    ({'perturbations': [{'damping_pct': 'a lot'}]}, 'damping_pct'),
    ({'perturbations': [{'toe_pct': 1}]}, r'perturbations\[0\].toe_pct unknown'),
    ({'perturbations': [{'sensor_noise': 0.1}]}, 'sensor_noise is not supported'),
    ({'perturbations': []}, 'non-empty list'),
    ({'seeds': [-1]}, 'seeds'),
    ({'duration_s': 0}, r'duration_s = 0 out of range'),
    ({'scenario': ['bump_30kmh']}, r"unknown key\(s\) \['scenario'\]"),
])
def test_bad_study_is_rejected_naming_the_key(changes, match):
    with pytest.raises(StudyError, match=match):
        study(**changes)


def test_bad_file(tmp_path):
    with pytest.raises(StudyError, match='not found'):
        load_study(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('scenarios: [unclosed\n')
    with pytest.raises(StudyError, match='not valid YAML'):
        load_study(bad)


def test_grid_is_the_full_product():
    s = study(architectures='all', perturbations=[{}, {'mass_pct': 10}, {'mass_pct': 10.0}],
              seeds=[0, 3])
    cases = s.cases()
    # duplicates are dropped: 1 scenario x 2 perturbations x 2 seeds x 5 architectures
    assert len(cases) == 1 * 2 * 2 * len(ARCHITECTURES)
    assert {c['architecture'] for c in cases} == set(ARCHITECTURES)
    assert s.metrics == tuple(METRICS)
    assert len({str(sorted(c.items())) for c in cases}) == len(cases)


def test_zero_perturbation_is_nominal():
    assert study(perturbations=[{'mass_pct': 0}, {}]).perturbations == ({},)
    assert perturbation_label({}) == 'nominal'
    assert perturbation_label({'stiffness_pct': -20.0, 'mass_pct': 10.0}) == \
        'mass+10,stiffness-20'


def test_case_key_names_the_case_and_the_code():
    c = study().cases()[0]
    k = case_key(c, 'v1')
    assert k == case_key(dict(c), 'v1')
    assert k != case_key(c, 'v2')
    assert k != case_key({**c, 'seed': 1}, 'v1')


def test_shipped_studies_load():
    from pathlib import Path
    root = Path(__file__).resolve().parents[3] / 'studies'
    full = load_study(root / 'controller_robustness.yaml')
    assert len(full.cases()) == 16 * 9 * 5           # the file's header
    assert set(full.architectures) == set(ARCHITECTURES)
    assert len(load_study(root / 'controller_robustness_2core.yaml').cases()) == 16 * 5 * 5
    assert len(load_study(root / 'do_no_harm_flow.yaml').cases()) == 4 * 3 * 2   # header

"""Fixtures shared by the unit tests: the thesis Table 3.2 SUV and its 7-DOF model."""

import pytest

from his.models import build_model
from his.params import load_vehicle


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle('suv_table3_2')


@pytest.fixture(scope='module')
def model(vehicle):
    return build_model(vehicle)

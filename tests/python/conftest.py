"""Fixtures of the Python tests: one small synthetic city per pytest session."""

import pytest

import tsrl
from tsrl_testing import make_city


@pytest.fixture(scope="session")
def city_dir(tmp_path_factory):
    return make_city(str(tmp_path_factory.mktemp("city") / "hangzhou"))


@pytest.fixture(scope="session")
def city(city_dir):
    return tsrl.load_city(city_dir)

"""Shared fixtures of the model tests (models are built once per session: compile cost)."""

from __future__ import annotations

import pytest

from rig_core.model import RigModel, load_parameters, load_scenario


@pytest.fixture(scope="session")
def params():
    return load_parameters()


@pytest.fixture(scope="session")
def braking():
    return load_scenario("braking")


@pytest.fixture(scope="session")
def rt_braking(params, braking):
    return RigModel(params=params, variant="realtime", scenario=braking)

"""Shared test configuration: a deterministic Hypothesis profile and the nominal parameters."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings
from pneuma.robot.model.params import NOMINAL, RobotParams

# "ci": no deadline (the first call of scipy's solvers is slow), a bounded number of examples and a
# derandomized search, so every run (locally and in CI) draws the same examples.
settings.register_profile("ci", deadline=None, max_examples=60, derandomize=True)
# "thorough": a longer randomized search, for looking for bugs (HYPOTHESIS_PROFILE=thorough).
settings.register_profile("thorough", deadline=None, max_examples=2000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def nominal_params() -> RobotParams:
    """The nominal parameter set the controllers use (session-scoped, so Hypothesis tests may use it)."""
    return NOMINAL


@pytest.fixture(scope="session", autouse=True)
def own_identification_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Identification results (robot/experiments/cache.py) kept for this run only, shared by its
    processes: the user's cache is neither read nor written."""
    os.environ["PNEUMA_CACHE"] = str(tmp_path_factory.mktemp("identification-cache"))

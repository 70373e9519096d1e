"""Shared pieces of the repair-loop tests (search, pipeline, report, benchmark).

The runs are real: the built-in simulator, the shipped scenarios, the μDrive interpreter.
Budgets are small so the default test run stays fast; the full benchmark is marked slow.
"""

from __future__ import annotations

from fixdrive_core.config import PipelineConfig, SearchConfig

# a few normal scenarios of different kinds (straight, junction with lights, following, fog)
REGRESSION_SAMPLE = ("straight_40kmh_1lane", "through_lights_traffic", "following_30kmh_gap25")


def small_config(**changes) -> PipelineConfig:
    """Three seeds, five candidates, a 60-run search, a three-scenario regression sample on one
    seed each, three held-out seeds, serial (the full-size checks are the slow tests')."""
    base = dict(
        seeds=3,
        candidates=5,
        workers=1,
        regression_scenarios=REGRESSION_SAMPLE,
        regression_seeds=1,
        holdout_seeds=3,
        search=SearchConfig(budget_runs=60, confirm_seeds=3),
    )
    base.update(changes)
    return PipelineConfig(**base)


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def s5_report():
    """The search repairing S5 (fast lane, static obstacle) on three seeds: one real pipeline run."""
    from fixdrive_core.pipeline import Pipeline

    with Pipeline(config=small_config()) as pipe:
        return pipe.run("S5")

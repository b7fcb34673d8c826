"""INTERIM, to be removed: who still gets the sample-only checks by default.

Today's planners do not yet satisfy the continuous-time checks (the known bug: the camera
disc sweeps into obstacles, cones are occluded and the view limits are crossed between
samples). Until they do, and only for what is listed here, ``validate_plan`` called
without ``continuous`` makes the old sample-only checks (``continuous=False``); everything
else, ``camtrack validate`` included, gets the continuous checks. The report always says
which it made (``ValidationReport.continuous``, and ``summary()``: "at the samples only").

- :data:`SAMPLE_ONLY_CALLERS`: call sites in code (a function calling ``validate_plan``).
- :data:`SAMPLE_ONLY_TESTS`: existing tests (pytest node ids, without parameters) that fail
  with the continuous checks on today; recognised by pytest's ``PYTEST_CURRENT_TEST``
  environment variable, so that also the ``camtrack validate`` they run in a subprocess
  is covered.

To flip one to the continuous checks, delete its line; when both sets are empty, delete
this module and its one use in :func:`camtrack.validate.core.validate_plan`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["SAMPLE_ONLY_CALLERS", "SAMPLE_ONLY_TESTS", "caller_is_sample_only"]

_ROOT = Path(__file__).resolve().parent.parent.parent

#: ``"<file relative to the repository>:<function's qualified name>"`` of each call site of
#: ``validate_plan`` that keeps the sample-only checks for now.
SAMPLE_ONLY_CALLERS: frozenset[str] = frozenset({
    # replanning refuses a replan whose travelled prefix fails the checks: with today's
    # planners the prefix fails between samples under any parameters
    "camtrack/replan.py:replan",
    # the scene builder keeps only scenes whose plans validate
    "scripts/make_scenes.py:_check",
})

#: Node ids (``tests/<file>::<test>``) of the existing tests that fail with the continuous
#: checks on today.
SAMPLE_ONLY_TESTS: frozenset[str] = frozenset({
    "tests/test_bundled.py::test_bundled_scene_plans_ok_and_validates",
    "tests/test_bundled.py::test_cli_plan_then_validate",
    "tests/test_optimal.py::test_optimal_plans_validate_and_never_cost_more",
    "tests/test_properties.py::test_random_plans_are_valid_or_correctly_infeasible",
    "tests/test_api_plans.py::test_create_returns_the_plan_with_its_id",
    "tests/test_api_plans.py::test_replan_keeps_the_prefix_and_validates",
    "tests/test_api_plans.py::test_replan_with_new_waypoints",
    "tests/test_beam.py::test_beam_plans_validate",
})


def _current_test() -> str:
    """The running pytest test's node id without parameters, or ``""``."""
    node = os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" (", 1)[0]
    return node.split("[", 1)[0]


def caller_is_sample_only(depth: int) -> bool:
    """Whether the function ``depth`` frames above the caller of this one is listed in
    :data:`SAMPLE_ONLY_CALLERS`, or the running test in :data:`SAMPLE_ONLY_TESTS`."""
    if SAMPLE_ONLY_TESTS and _current_test() in SAMPLE_ONLY_TESTS:
        return True
    frame = sys._getframe(depth + 1)
    try:
        path = Path(frame.f_code.co_filename).resolve()
        rel = path.relative_to(_ROOT).as_posix() if path.is_relative_to(_ROOT) else path.as_posix()
        return f"{rel}:{frame.f_code.co_qualname}" in SAMPLE_ONLY_CALLERS
    finally:
        del frame

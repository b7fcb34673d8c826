"""The golden plans: every bundled scene, the paper's three weightings, both planners (and a
few variants over other code paths) plan exactly as recorded in tests/data/golden/plans.json.

A reorganisation of the code must leave these untouched. A change that means to change plans
regenerates the file (``python tests/_golden.py --write``) and says so."""

from __future__ import annotations

import json

import pytest
from _golden import GOLDEN, cases, compare, fingerprint

WANT = json.loads(GOLDEN.read_text(encoding="utf-8"))
CASES = cases()


def test_golden_covers_every_case():
    assert set(WANT) == set(CASES)
    assert len(WANT) >= 30


@pytest.mark.parametrize("cid", sorted(CASES))
def test_plan_is_unchanged(cid):
    got = fingerprint(CASES[cid]())
    diffs = compare(WANT[cid], got)
    assert not diffs, f"{cid} changed: " + "; ".join(diffs)


def test_compare_sees_a_moved_sample_and_a_new_count():
    cid = next(c for c in sorted(WANT) if WANT[c].get("n", 0) > 48)
    moved = json.loads(json.dumps(WANT[cid]))
    moved["every16"][3][4] += 1e-6 * max(1.0, abs(moved["every16"][3][4]))
    moved["expanded"] += 1
    diffs = compare(WANT[cid], moved)
    assert any(d.startswith("every16") for d in diffs) and any(d.startswith("expanded") for d in diffs)
    assert compare(WANT[cid], WANT[cid]) == []

"""Every bundled scene plans ok under each of the paper's three weighting cases, and the
exact validator accepts it; the CLI writes plans that `camtrack validate` accepts."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from camtrack import Weights
from camtrack.bundled import BUNDLED_DIR, bundled_scenes
from camtrack.planner import plan_tour
from camtrack.plan import Plan
from camtrack.validate import validate_plan

from helpers import PAPER_CASES

SCENES = bundled_scenes()


def test_bundled_set_is_complete():
    assert {"paper-fig3", "paper-fig4", "factory", "museum"} <= set(SCENES)
    assert any(s.extra.get("source") or "import" in s.description.lower() for s in SCENES.values())
    for sid, s in SCENES.items():
        assert s.tour is not None and s.description, sid
    kinds = {o.blocks for o in SCENES["factory"].obstacles}
    assert "motion" in kinds and any(o.kind == "glass" for o in SCENES["factory"].obstacles)
    assert any(o.blocks == "view" and o.kind == "banner" for o in SCENES["museum"].obstacles)


@pytest.mark.parametrize("sid", sorted(SCENES))
@pytest.mark.parametrize("case", sorted(PAPER_CASES))
def test_bundled_scene_plans_ok_and_validates(sid, case):
    scene = SCENES[sid]
    plan = plan_tour(scene, weights=Weights(**PAPER_CASES[case]))
    assert plan.status == "ok", plan.failure
    report = validate_plan(scene, plan)
    assert report.ok, report.summary()
    # round trip through the document keeps it valid
    again = Plan.from_dict(json.loads(json.dumps(plan.to_dict())))
    assert validate_plan(scene, again).ok


def test_paper_scenes_have_the_papers_step_counts():
    assert plan_tour(SCENES["paper-fig3"]).n == 257
    assert plan_tour(SCENES["paper-fig4"]).n == 515


@pytest.mark.parametrize("sid", sorted(SCENES))
def test_cli_plan_then_validate(sid, tmp_path):
    out = tmp_path / f"{sid}.plan.json"
    scene_file = BUNDLED_DIR / f"{sid}.json"
    r = subprocess.run([sys.executable, "-m", "camtrack.cli", "plan", str(scene_file), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "ok:" in r.stderr and out.exists()
    v = subprocess.run([sys.executable, "-m", "camtrack.cli", "validate", str(scene_file), str(out)],
                       capture_output=True, text=True, timeout=120)
    assert v.returncode == 0, v.stdout + v.stderr
    assert "valid:" in v.stdout

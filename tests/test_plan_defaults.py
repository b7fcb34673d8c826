"""Planning with the scene's defaults (issue: real maps out of the box): partial params fill
from the scene, the speed cap and the size check answer before any search, an infeasible
plan carries a tested suggestion, and the command line and the API expose all of it."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import camtrack
from camtrack import ParamsError, Scene
from camtrack.cli import main
from camtrack.defaults import effective_params
from camtrack.estimate import speed_caps
from camtrack.guide import plan_guide
from camtrack.params import Weights
from camtrack.planner import track
from camtrack.request import PlanRequest
from camtrack.tracking import TargetTrajectory
from camtrack.validate import validate_plan

ROOT = Path(__file__).resolve().parent.parent

HALL = {"name": "hall", "units": "m", "bounds": [0, 0, 30, 24], "obstacles": [],
        "tour": {"waypoints": [[3, 3], [25, 3], [25, 20]]}}
CORRIDOR = {"name": "corridor", "units": "m", "bounds": [0, 0, 30, 10],
            "obstacles": [{"id": "north", "polygon": [[0, 6], [30, 6], [30, 10], [0, 10]]},
                          {"id": "south", "polygon": [[0, 0], [30, 0], [30, 4], [0, 4]]}],
            "tour": {"waypoints": [[2, 5], [28, 5]]}}

#: A 3 x 2 m room: a camera 1 m (the default l_min) from a guide starting 0.6 m from its west
#: wall, heading east, would stand outside the room in every direction of the range.
ROOM = {"name": "small room", "units": "m", "bounds": [0, 0, 3, 2], "obstacles": [],
        "tour": {"waypoints": [[0.6, 1.0], [2.4, 1.0]]}}


def _req(doc, **kw) -> PlanRequest:
    return PlanRequest.from_dict({"scene": doc, **kw}, scene_lookup=lambda s: None)


def test_no_params_plans_with_the_scenes_defaults_and_partial_params_fill_from_them():
    sc = Scene.from_dict(HALL)
    plan = camtrack.plan_tour(sc)
    assert plan.status == "ok" and plan.params.l_max == 5.0 and plan.params.guide_radius == 0.3
    assert plan.params.dt == pytest.approx(plan.params.dp / plan.params.v_max)  # derived from the speed
    req = _req(HALL, params={"l_min": 2})
    assert (req.params.l_min, req.params.l0, req.params.l_max) == (2.0, 2.5, 5.0)  # not 12 / 20 / 60
    assert req.params == effective_params(sc, {"l_min": 2})


def test_paper_scenes_keep_their_stated_parameters():
    sc = camtrack.bundled_scene("paper-fig4")
    plan = camtrack.plan_tour(sc)
    assert plan.status == "ok" and plan.n == 515  # the paper's 515 steps
    assert plan.params.dt == 0.5 and (plan.params.l_min, plan.params.l0, plan.params.l_max) == (12, 20, 60)


def test_old_fixed_dt_capped_the_camera_below_the_guide_and_derived_dt_plans_ok():
    """l 3 to 6 m, dt 0.5 s: the grid let the camera move at most 0.75 m/s relative to the guide, less
    than the guide's 1 m/s; the search failed at the first corner. dt from the speed plans ok.
    (With l_min 3.5 no camera follows the turn at the end at every instant: the old plan's
    chords cut inside l_min, so l_min is 3 here.)"""
    sc = Scene.from_dict(HALL)
    params = effective_params(sc, {"l_min": 3.0, "l0": 4, "l_max": 6})
    assert params.dt is None
    plan = camtrack.plan_tour(sc, params=params)
    assert plan.status == "ok", plan.failure
    assert validate_plan(sc, plan).ok
    old = replace(params, dt=0.5, guide_accel=None)  # the old default: constant speed too
    assert speed_caps(old).cap < old.guide_speed <= speed_caps(params).cap
    guide = plan_guide(sc, sc.tour.waypoints, old)
    res, _, _ = track(sc, TargetTrajectory(guide.t, guide.xy, guide.theta), weights=Weights(), params=old)
    assert res.status == "infeasible" and res.failure.reasons["speed"] > 0  # what the old default did
    t0 = time.monotonic()
    with pytest.raises(ParamsError) as e:  # now: a clear error, before any search
        camtrack.plan_tour(sc, params=old)
    assert e.value.where == "params.dt" and f"{speed_caps(old).cap:.3g} m/s" in e.value.message and "1 m/s" in e.value.message
    assert f"dt = dp / v_max = {params.time_step:.3g} s" in e.value.message  # the fix: the derived dt, planned above
    fits = float(e.value.message.split("lower dt to at most ")[1].split(" s")[0])
    assert speed_caps(replace(old, dt=fits)).cap >= old.guide_speed > speed_caps(replace(old, dt=fits * 1.01)).cap
    assert time.monotonic() - t0 < 30


def test_a_huge_search_is_refused_at_once_naming_the_parameter():
    sc = Scene.from_dict(HALL)
    with pytest.raises(ParamsError, match="dphi_deg"):
        camtrack.plan_tour(sc, params=effective_params(sc, {"dphi_deg": 1e-6}))


def test_an_infeasible_tour_carries_a_suggestion_that_plans_ok():
    plan = _req(CORRIDOR, params={"camera_radius": 1.5}).run()
    assert plan.status == "infeasible"
    sug = plan.failure.suggestion
    assert sug["param"] == "camera_radius" and sug["unit"] == "m" and sug["value"] < 1.5
    assert sug["message"] == f"feasible with camera_radius <= {sug['value']:g} m"
    sc = Scene.from_dict(CORRIDOR)
    fixed = camtrack.plan_tour(sc, params=effective_params(sc, {"camera_radius": sug["value"]}))
    assert fixed.status == "ok" and validate_plan(sc, fixed).ok
    doc = plan.to_dict()  # the failure's optional suggestion round-trips; old documents still read
    assert camtrack.Plan.from_dict(doc).failure.suggestion == sug
    del doc["failure"]["suggestion"]
    assert camtrack.Plan.from_dict(doc).failure.suggestion is None


def test_a_default_that_cannot_follow_the_tour_is_fitted_and_the_plan_says_so():
    req = _req(ROOM)
    plan = req.run()
    assert plan.status == "ok" and [f["param"] for f in plan.fitted] == ["l_min"]
    f = plan.fitted[0]
    assert f["default"] == req.params.l_min == 1.0 and plan.params.l_min == f["value"] < 1.0
    assert f["unit"] == "m" and f["message"].startswith(f"l_min fitted to {f['value']:g} m: with the default 1 m, ")
    sc = Scene.from_dict(ROOM)
    assert camtrack.plan_tour(sc, params=req.params).status == "infeasible"  # the default truly cannot
    assert validate_plan(sc, plan).ok
    doc = plan.to_dict()  # round-trips; a plan without it (every plan before) reads as none fitted
    assert camtrack.Plan.from_dict(doc).fitted == plan.fitted
    del doc["fitted"]
    assert camtrack.Plan.from_dict(doc).fitted == ()
    assert "fitted" not in camtrack.plan_tour(sc, params=req.params).to_dict()
    doc["fitted"] = [{"param": "l_min", "value": "0.6"}]
    with pytest.raises(camtrack.PlanError, match=r"fitted\[0\]"):
        camtrack.Plan.from_dict(doc)


def test_a_value_the_request_states_is_never_fitted():
    plan = _req(ROOM, params={"l_min": 1.0, "phi_range_deg": 220}).run()
    assert plan.status == "infeasible" and plan.fitted == ()
    assert plan.failure.suggestion["param"] == "l_min"  # the same help, as a suggestion
    only_lmin = _req(ROOM, params={"l_min": 1.0})  # the direction range is left to the default: tried, no help
    assert only_lmin.run().failure.suggestion == plan.failure.suggestion
    sc = Scene.from_dict(ROOM)
    assert camtrack.plan_tour(sc, params=replace(only_lmin.params, phi_range_deg=360.0)).status == "infeasible"


def test_the_fitting_and_the_suggestion_share_one_budget(monkeypatch):
    import camtrack.request as request_module

    calls = []
    real = request_module.suggest_fix

    def recorded(*a, **kw):
        t0 = time.monotonic()
        out = real(*a, **kw)
        calls.append((kw["names"], kw["budget_s"], time.monotonic() - t0))
        return out

    monkeypatch.setattr(request_module, "suggest_fix", recorded)
    plan = _req(ROOM, params={"l_min": 1.0}).run()  # the direction range is fitted first, in vain
    assert plan.status == "infeasible" and plan.failure.suggestion["param"] == "l_min"
    (first, b1, spent), (second, b2, _) = calls
    assert first == ("phi_range_deg",) and "phi_range_deg" not in second and "l_min" in second
    assert b1 <= request_module.BUDGET_S and b2 <= b1 - spent + 1e-3


def test_cli_and_api_say_what_was_fitted(tmp_path, capsys, client):
    rc = main(["plan", _write(tmp_path, ROOM), "--out", str(tmp_path / "p.json")])
    err = capsys.readouterr().err
    assert rc == 0 and "\n  fitted: l_min fitted to " in err
    assert json.loads((tmp_path / "p.json").read_text())["fitted"][0]["param"] == "l_min"
    r = client.post("/api/plans", json={"scene": ROOM})
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["status"] == "ok" and body["fitted"][0]["param"] == "l_min"
    assert client.get(f"/api/plans/{body['id']}").json()["fitted"] == body["fitted"]


def test_library_plan_tour_searches_no_suggestion():
    sc = Scene.from_dict(CORRIDOR)
    plan = camtrack.plan_tour(sc, params=effective_params(sc, {"camera_radius": 1.5}))
    assert plan.status == "infeasible" and plan.failure.suggestion is None


# -- command line ---------------------------------------------------------------------------
def _write(tmp_path, doc) -> str:
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(doc))
    return str(p)


def test_cli_plans_waypoints_params_and_weights(tmp_path, capsys):
    scene = _write(tmp_path, HALL)
    out = tmp_path / "plan.json"
    rc = main(["plan", scene, "--waypoints", "3,3 20,3 20,15", "--weights", "direction=100", "--param", "l_min=2",
               "--param", "v_max=3", "--deadline", "30", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    plan = json.loads(out.read_text())
    assert plan["status"] == "ok" and plan["waypoints"] == [[3, 3], [20, 3], [20, 15]]
    assert plan["params"]["l_min"] == 2 and plan["params"]["v_max"] == 3 and plan["params"]["l_max"] == 5
    assert plan["weights"]["direction"] == 100 and "m/s" in err


def test_a_scene_without_a_tour_names_one_across_it_and_the_cli_plans_it(tmp_path, capsys):
    """Planned without waypoints, a map with no tour is refused with the waypoints of one
    across its largest open area; ``--waypoints across`` plans exactly those, ok and valid
    at every instant."""
    room = {"name": "room", "units": "m", "bounds": [0, 0, 20, 12],
            "obstacles": [{"id": "table", "polygon": [[8, 4], [12, 4], [12, 8], [8, 8]]}]}
    scene = _write(tmp_path, room)
    assert main(["plan", scene]) == 2
    err = capsys.readouterr().err
    assert "has no default tour" in err and "--waypoints across" in err
    pts = [[float(v) for v in p.split(",")] for p in err.split("largest open area: ")[1].split(";")[0].split()]
    out = tmp_path / "plan.json"
    assert main(["plan", scene, "--waypoints", "across", "--out", str(out)]) == 0, capsys.readouterr().err
    plan = json.loads(out.read_text())
    assert plan["status"] == "ok" and len(plan["waypoints"]) == 2
    np.testing.assert_allclose(plan["waypoints"], pts, atol=1e-4)  # the message prints 6 digits
    assert (plan["waypoints"][1][0] - plan["waypoints"][0][0]) ** 2 + (plan["waypoints"][1][1] - plan["waypoints"][0][1]) ** 2 > 10 ** 2
    assert validate_plan(Scene.from_dict(room), camtrack.Plan.from_dict(plan)).ok
    with pytest.raises(camtrack.RequestError, match="largest open area"):
        _req(room)
    assert main(["plan", "--request", str(tmp_path / "x.json"), "--waypoints", "across"]) == 2


@pytest.mark.parametrize("argv, names", [
    (["--param", "l_min=abc"], "--param l_min=abc"),
    (["--param", "l_min"], "--param 'l_min'"),
    (["--param", "nope=1"], "--param nope=1"),
    (["--weights", "direction=-1"], "--weights direction=-1"),
    (["--waypoints", "1,2"], "--waypoints"),
    (["--waypoints", "1,2 x,3"], "--waypoints"),
    (["--deadline", "0"], "--deadline"),
    (["--param", "dphi_deg=1e-6"], "dphi_deg"),
])
def test_cli_bad_values_exit_2_naming_the_option(tmp_path, capsys, argv, names):
    t0 = time.monotonic()
    rc = main(["plan", _write(tmp_path, HALL), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and names in err and err.count("\n") == 1, err
    assert time.monotonic() - t0 < 20  # at once, before any search


def test_cli_prints_the_suggestion_and_exits_3(tmp_path, capsys):
    rc = main(["plan", _write(tmp_path, CORRIDOR), "--param", "camera_radius=1.5", "--out", str(tmp_path / "p.json")])
    err = capsys.readouterr().err
    assert rc == 3 and "suggestion: feasible with camera_radius <=" in err and "--param camera_radius=" in err


def test_cli_scenes_defaults_prints_units(capsys):
    assert main(["scenes", "--defaults", "westport"]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.split()[0] == "l_max")
    assert line.split()[1:] == ["8", "m"]  # the tour's stated value, in metres
    assert any(ln.split()[0] == "dt" and "(derived)" in ln for ln in out.splitlines())
    assert {ln.split()[0] for ln in out.splitlines() if "(fitted to a tour it cannot follow" in ln} == \
        {"l_min", "phi_range_deg"}
    assert main(["scenes", "--defaults", "no-such-scene"]) == 2


def test_cli_plan_of_a_bundled_scene_still_works():
    r = subprocess.run([sys.executable, "-m", "camtrack.cli", "plan", "paper-fig3", "--compact"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["status"] == "ok" and r.stderr.startswith("ok: 257 samples")


# -- API -------------------------------------------------------------------------------------
def test_api_scene_carries_its_defaults(client):
    r = client.get("/api/scenes/westport", params={"defaults": "true"})
    assert r.status_code == 200 and r.json()["defaults"]["l_max"] == 8.0 and r.json()["defaults"]["dt"] is None
    assert "/api/scenes/westport/defaults" in r.headers["link"]
    assert "defaults" not in client.get("/api/scenes/westport").json()  # the plain document is unchanged


def test_api_refuses_a_huge_search_and_returns_the_suggestion(client):
    r = client.post("/api/plans", json={"scene": HALL, "params": {"dphi_deg": 1e-6}})
    assert r.status_code == 422 and "dphi_deg" in json.dumps(r.json())
    r = client.post("/api/plans", json={"scene": HALL, "params": {"l_max": 6, "l0": 4, "l_min": 3.5, "dt": 0.5}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "dt"
    r = client.post("/api/plans", json={"scene": CORRIDOR, "params": {"camera_radius": 1.5}})
    assert r.status_code == 201, r.text
    sug = r.json()["failure"]["suggestion"]
    assert sug["param"] == "camera_radius" and sug["message"].endswith(" m")


def test_a_camera_slower_than_the_guide_is_answered_by_the_search_not_refused():
    sc = Scene.from_dict(HALL)
    plan = _req(HALL, params={"v_max": 0.5}).run()  # v_max's own limit, not the grid's: no ParamsError
    assert plan.status == "infeasible" and plan.failure.reasons["speed"] > 0
    sug = plan.failure.suggestion
    assert sug["param"] == "v_max" and sug["unit"] == "m/s" and sug["message"].startswith("feasible with v_max >= ")
    assert camtrack.plan_tour(sc, params=effective_params(sc, {"v_max": sug["value"]})).status == "ok"

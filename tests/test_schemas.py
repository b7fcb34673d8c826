"""The public documents' models (``camtrack/documents.py``), their checked-in JSON Schemas
(``docs/schemas/``) and the generated parts of ``docs/formats.md``.

(a) the checked-in files equal what ``scripts/make_schemas.py`` writes; (b) real documents
(every bundled scene, real plans, requests, the examples in ``docs/formats.md``) validate;
(c) wrong documents are refused, by the models and by the library alike.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import re
from dataclasses import fields
from pathlib import Path

import jsonschema_rs  # a pinned dev dependency: a missing one fails, never skips
import pytest
from pydantic import BaseModel, ValidationError

import camtrack
from camtrack.documents import (PARAM_FIELDS, STATS_FIELDS, WEIGHT_FIELDS, GeoJSONDocument, ParamsOverrides,
                                PlanDocument, PlanParams, PlanRequestDocument, PlanStatsDocument, SceneDocument,
                                WeightsOverrides, json_schemas)
from camtrack.params import Params, ParamsError, Weights
from camtrack.plan import Plan, PlanError, PlanStats
from camtrack.request import PlanRequest
from camtrack.scene import Scene, SceneError

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted((ROOT / "scenes").glob("*.json"))
FORMATS = ROOT / "docs" / "formats.md"
REQUEST = {"scene_id": "factory", "waypoints": [[12, 38], [58, 39], [104, 39]],
           "weights": {"time": 1000, "direction": 0, "distance": 100, "movement": 0},
           "params": {"l_min": 12, "l0": 20, "l_max": 60}, "planner": "bfp", "start": {"phi_deg": -90, "l": 20}}
SMALL = {"schema": "camtrack.scene/1", "name": "box", "bounds": [0, 0, 40, 30],
         "obstacles": [{"id": "a", "polygon": [[18, 4], [22, 4], [22, 8], [18, 8]]}],
         "tour": {"waypoints": [[5, 15], [35, 15]]}}


def _make_schemas():
    spec = importlib.util.spec_from_file_location("make_schemas", ROOT / "scripts" / "make_schemas.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rejects(model: type[BaseModel], doc: dict) -> ValidationError:
    with pytest.raises(ValidationError) as info:
        model.model_validate(doc)
    return info.value


def _lookup(scene_id: str) -> Scene | None:
    return camtrack.bundled_scene(scene_id)


# -- (a) the checked-in files are what the script writes -----------------------------------
def test_checked_in_schemas_and_tables_are_up_to_date():
    stale = []
    for path, text in _make_schemas().generated_files().items():
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            stale.append(str(path.relative_to(ROOT)))
    assert not stale, f"out of date: {', '.join(stale)}; run `python scripts/make_schemas.py`"


def test_the_schema_files_are_deterministic_and_named():
    a, b = json_schemas(), json_schemas()
    assert a == b
    assert set(a) == {"camtrack.scene-1.schema.json", "camtrack.request-1.schema.json", "camtrack.plan-1.schema.json"}
    for name, schema in a.items():
        assert schema["$id"] == name and schema["$schema"].endswith("/draft/2020-12/schema")
    assert a["camtrack.scene-1.schema.json"]["title"] == "camtrack.scene/1"
    assert a["camtrack.plan-1.schema.json"]["properties"]["schema"]["const"] == "camtrack.plan/1"


def test_every_library_field_is_documented_with_its_default():
    assert set(PARAM_FIELDS) == {f.name for f in fields(Params)}
    assert set(WEIGHT_FIELDS) == {f.name for f in fields(Weights)}
    assert set(STATS_FIELDS) == {f.name for f in fields(PlanStats)}
    for model, cls in ((ParamsOverrides, Params), (WeightsOverrides, Weights)):
        props = model.model_json_schema()["properties"]
        assert list(props) == [f.name for f in fields(cls)]
        for f in fields(cls):
            want = list(f.default) if isinstance(f.default, tuple) else f.default
            assert props[f.name]["default"] == want, f.name
            assert "(undocumented)" not in props[f.name]["description"], f.name
    assert set(PlanParams.model_fields) == {f.name for f in fields(Params)}
    assert set(PlanStatsDocument.model_fields) == {f.name for f in fields(PlanStats)}
    for unit_field in ("dt", "v_max", "fov_half_angle_deg", "grid"):
        assert ParamsOverrides.model_json_schema()["properties"][unit_field]["x-unit"]


def test_enumerations_match_the_library():
    from camtrack.plan import STATUSES
    from camtrack.planner import PLANNERS
    from camtrack.scene import BLOCKS

    props = ParamsOverrides.model_json_schema()["properties"]
    for name in ("queue", "legality"):
        for value in props[name]["enum"]:
            assert getattr(Params.from_dict({name: value}), name) == value
        with pytest.raises(ParamsError):
            Params.from_dict({name: "no-such-mode"})
    plan = PlanDocument.model_json_schema()
    assert tuple(plan["properties"]["status"]["enum"]) == STATUSES
    assert tuple(plan["properties"]["planner"]["enum"]) == PLANNERS
    assert tuple(SceneDocument.model_json_schema()["$defs"]["ObstacleDocument"]["properties"]["blocks"]["enum"]) \
        == BLOCKS


# -- (b) real documents validate -------------------------------------------------------------
@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_bundled_scene_documents_validate(path):
    doc = json.loads(path.read_text(encoding="utf-8"))
    SceneDocument.model_validate(doc)
    normalised = Scene.from_dict(doc).to_dict()
    SceneDocument.model_validate(normalised)
    assert set(doc) - {"schema", "name", "units", "description", "bounds", "obstacles", "tour", "resolution"} \
        <= set(SceneDocument.model_validate(doc).model_extra)


@pytest.fixture(scope="module")
def museum_plan() -> dict:
    return camtrack.plan_tour(camtrack.bundled_scene("museum")).to_dict()


def test_a_real_plan_validates(museum_plan):
    assert museum_plan["status"] == "ok" and museum_plan["samples"]
    PlanDocument.model_validate(museum_plan)
    PlanDocument.model_validate(json.loads(json.dumps(museum_plan)))
    stored = {**museum_plan, "replanned_from": {"plan_id": "abcdefghijkl", "from_t": 10.0}}
    assert PlanDocument.model_validate(stored).replanned_from.from_t == 10.0


def test_an_infeasible_plan_with_its_failure_validates():
    scene = Scene.from_dict(SMALL)
    plan = camtrack.plan_tour(scene, params=Params(l_min=30, l0=35, l_max=40))
    doc = plan.to_dict()
    assert doc["status"] == "infeasible" and doc["failure"]["reasons"]["bounds"] > 0
    got = PlanDocument.model_validate(doc)
    assert got.failure is not None and got.failure.time_index == len(doc["samples"])


def test_a_request_document_validates_and_the_library_plans_it():
    PlanRequestDocument.model_validate(REQUEST)
    assert PlanRequest.from_dict(copy.deepcopy(REQUEST), scene_lookup=_lookup).planner == "bfp"
    inline = {"scene": SMALL, "params": {"grid": [64, 48], "dt": None, "guide_heading_deg": 90}}
    PlanRequestDocument.model_validate(inline)
    PlanRequest.from_dict(copy.deepcopy(inline), scene_lookup=_lookup)


def _doc_examples() -> dict[str, dict]:
    text = FORMATS.read_text(encoding="utf-8")
    found = re.findall(r"<!-- example: (\w+) -->\n```json\n(.*?)\n```", text, re.S)
    return {name: json.loads(body) for name, body in found}


def test_the_examples_in_formats_md_are_valid():
    ex = _doc_examples()
    assert set(ex) == {"scene", "geojson", "request", "plan"}
    SceneDocument.model_validate(ex["scene"])
    scene = Scene.from_dict(ex["scene"])
    assert scene.extra == {"source": "kept as it is"} and scene.obstacles[3].holes
    GeoJSONDocument.model_validate(ex["geojson"])
    assert [o.id for o in camtrack.scene.geojson_to_scene(ex["geojson"]).obstacles] == ["pillar"]
    PlanRequestDocument.model_validate(ex["request"])
    assert ex["request"] == REQUEST
    PlanDocument.model_validate(ex["plan"])
    assert Plan.from_dict(ex["plan"]).n == 2
    assert ex["plan"]["scene"]["sha256"] == camtrack.bundled_scene("factory").sha256


def test_real_documents_validate_against_the_checked_in_json_schemas(museum_plan):
    check = {name: jsonschema_rs.validator_for(json.loads((ROOT / "docs" / "schemas" / name).read_text()))
             for name in json_schemas()}
    for path in SCENES:
        check["camtrack.scene-1.schema.json"].validate(json.loads(path.read_text(encoding="utf-8")))
    check["camtrack.plan-1.schema.json"].validate(json.loads(json.dumps(museum_plan)))
    check["camtrack.request-1.schema.json"].validate(REQUEST)
    bad = {**REQUEST, "params": {"bogus": 1}}
    assert not check["camtrack.request-1.schema.json"].is_valid(bad)
    assert not check["camtrack.scene-1.schema.json"].is_valid({**SMALL, "schema": "camtrack.scene/2"})
    assert not check["camtrack.plan-1.schema.json"].is_valid({**museum_plan, "status": "done"})


# -- (c) wrong documents are refused ---------------------------------------------------------
def test_a_wrong_schema_string_is_refused():
    err = _rejects(SceneDocument, {**SMALL, "schema": "camtrack.scene/2"})
    assert err.errors()[0]["loc"] == ("schema",)
    with pytest.raises(SceneError):
        Scene.from_dict({**SMALL, "schema": "camtrack.scene/2"})
    plan = {"schema": "camtrack.plan/2", "status": "ok"}
    assert ("schema",) in [e["loc"] for e in _rejects(PlanDocument, plan).errors()]
    with pytest.raises(PlanError):
        Plan.from_dict(plan)


@pytest.mark.parametrize("value", ["40", True, None, [40]])
def test_a_non_numeric_bound_is_refused(value):
    doc = {**SMALL, "bounds": [0, 0, value, 30]}
    assert _rejects(SceneDocument, doc).errors()[0]["loc"][:2] == ("bounds", 2)
    with pytest.raises(SceneError):
        Scene.from_dict(doc)


def test_an_unknown_params_field_is_refused():
    doc = {**REQUEST, "params": {"l_min": 12, "lmax": 60}}
    assert _rejects(PlanRequestDocument, doc).errors()[0]["loc"] == ("params", "lmax")
    with pytest.raises(camtrack.RequestError):
        PlanRequest.from_dict(doc, scene_lookup=_lookup)
    tour = {**SMALL, "tour": {"waypoints": [[5, 15], [35, 15]], "params": {"speed": 1}}}
    assert _rejects(SceneDocument, tour).errors()[0]["loc"] == ("tour", "params", "speed")
    with pytest.raises(SceneError):
        Scene.from_dict(tour)


@pytest.mark.parametrize("doc,loc", [
    ({**REQUEST, "bogus": 1}, ("bogus",)),
    ({**REQUEST, "planner": "magic"}, ("planner",)),
    ({**REQUEST, "planner": None}, ("planner",)),
    ({**REQUEST, "waypoints": [[12, 38]]}, ("waypoints",)),
    ({**REQUEST, "waypoints": [[12, 38], [58, 39, 0]]}, ("waypoints", 1)),
    ({**REQUEST, "weights": {"distance": -1}}, ("weights", "distance")),
    ({**REQUEST, "params": {"fov_half_angle_deg": 90}}, ("params", "fov_half_angle_deg")),
    ({**REQUEST, "params": {"grid": [1, 128]}}, ("params", "grid", 0)),
    ({**REQUEST, "params": {"max_steps": 3.0}}, ("params", "max_steps")),
    ({**REQUEST, "params": {"smoothing": 1}}, ("params", "smoothing")),
    ({**REQUEST, "params": {"l_min": None}}, ("params", "l_min")),
    ({**REQUEST, "start": {"l": None}}, ("start", "l")),
    ({**REQUEST, "start": {"phi": 0}}, ("start", "phi")),
])
def test_wrong_requests_are_refused_by_the_model_and_the_library(doc, loc):
    assert _rejects(PlanRequestDocument, doc).errors()[0]["loc"][:len(loc)] == loc
    with pytest.raises(camtrack.RequestError):
        PlanRequest.from_dict(copy.deepcopy(doc), scene_lookup=_lookup)


@pytest.mark.parametrize("change", [
    {"blocks": "walls"}, {"polygon": [[1, 1], [2, 2]]}, {"height": -1.0}, {"id": None}, {"id": True},
    {"kind": 3}, {"holes": [[[1, 1], [2, 1]]]},
])
def test_wrong_obstacles_are_refused_by_the_model_and_the_library(change):
    doc = copy.deepcopy(SMALL)
    doc["obstacles"][0].update(change)
    assert _rejects(SceneDocument, doc).errors()[0]["loc"][:2] == ("obstacles", 0)
    with pytest.raises(SceneError):
        Scene.from_dict(doc)


def test_plans_missing_parts_are_refused(museum_plan):
    no_camera = copy.deepcopy(museum_plan)
    del no_camera["samples"][3]["camera"]
    assert _rejects(PlanDocument, no_camera).errors()[0]["loc"] == ("samples", 3, "camera")
    with pytest.raises(PlanError):
        Plan.from_dict(no_camera)
    unknown_param = copy.deepcopy(museum_plan)
    unknown_param["params"]["zoom"] = 2
    assert _rejects(PlanDocument, unknown_param).errors()[0]["loc"] == ("params", "zoom")
    with pytest.raises(ParamsError):
        Plan.from_dict(unknown_param)
    assert _rejects(PlanDocument, {**museum_plan, "stats": {**museum_plan["stats"], "expanded": -1}})

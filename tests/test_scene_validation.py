"""Scene.from_dict / Scene.validate: every error names where it is and why."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from camtrack.scene import Obstacle, Scene, SceneError

BASE = {
    "schema": "camtrack.scene/1",
    "name": "t",
    "bounds": [0, 0, 100, 50],
    "obstacles": [
        {"id": "press-1", "polygon": [[10, 10], [30, 10], [30, 20], [10, 20]], "blocks": "both"},
        {"id": "glass", "polygon": [[40, 10], [41, 10], [41, 40], [40, 40]], "blocks": "motion"},
        {"id": "banner", "polygon": [[60, 10], [70, 10], [70, 12], [60, 12]], "blocks": "view"},
    ],
    "tour": {"waypoints": [[5, 5], [50, 25], [95, 45]]},
}


def doc(**changes):
    d = copy.deepcopy(BASE)
    for path, value in changes.items():
        *head, last = path.split("__")
        node = d
        for key in head:
            node = node[int(key)] if isinstance(node, list) else node[key]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return d


def error(d) -> SceneError:
    with pytest.raises(SceneError) as e:
        Scene.from_dict(d)
    return e.value


def test_base_document_is_valid_and_round_trips():
    s = Scene.from_dict(BASE)
    assert [o.id for o in s.obstacles] == ["press-1", "glass", "banner"]
    assert Scene.from_dict(json.loads(json.dumps(s.to_dict()))).sha256 == s.sha256


def test_fewer_than_three_vertices():
    e = error(doc(obstacles__0__polygon=[[10, 10], [30, 10]]))
    assert e.where == "obstacles[0] (id 'press-1').polygon"
    assert "at least 3 distinct vertices" in e.message and "has 2" in e.message
    # three points but two of them equal
    e = error(doc(obstacles__1__polygon=[[40, 10], [41, 10], [40, 10]]))
    assert e.where == "obstacles[1] (id 'glass').polygon"
    assert "at least 3 distinct vertices" in e.message


def test_self_intersecting_ring():
    e = error(doc(obstacles__0__polygon=[[10, 10], [30, 20], [30, 10], [10, 20]]))
    assert e.where == "obstacles[0] (id 'press-1').polygon[0]"
    assert "self-intersecting ring" in e.message and "edge 0-1 crosses edge 2-3" in e.message


def test_self_intersecting_hole():
    hole = [[12, 12], [14, 14], [14, 12], [12, 14]]
    e = error(doc(obstacles__0__holes=[hole]))
    assert e.where == "obstacles[0] (id 'press-1').holes[0][0]"
    assert "self-intersecting ring" in e.message


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_number(bad):
    e = error(doc(obstacles__2__polygon=[[60, 10], [70, bad], [70, 12], [60, 12]]))
    assert e.where == "obstacles[2] (id 'banner').polygon[1][1]"
    assert "non-finite number" in e.message
    e = error(doc(bounds=[0, 0, bad, 50]))
    assert e.where == "bounds[2]" and "non-finite" in e.message
    e = error(doc(tour={"waypoints": [[5, 5], [bad, 3]]}))
    assert e.where == "tour.waypoints[1][0]" and "non-finite" in e.message


def test_non_finite_number_from_json_text():
    text = json.dumps(doc(obstacles__0__polygon=[[10, 10], [30, float("nan")], [30, 20]]))
    e = error(json.loads(text))
    assert e.where == "obstacles[0] (id 'press-1').polygon[1][1]"


def test_not_a_number():
    e = error(doc(obstacles__0__polygon=[[10, 10], [30, "10"], [30, 20]]))
    assert e.where == "obstacles[0] (id 'press-1').polygon[1][1]"
    assert "expected a number" in e.message


def test_geometry_outside_bounds():
    e = error(doc(obstacles__1__polygon=[[40, 10], [41, 10], [41, 55], [40, 55]]))
    assert e.where == "obstacles[1] (id 'glass').polygon[2]"
    assert "lies outside the bounds" in e.message and "[41.0, 55.0]" in e.message
    e = error(doc(obstacles__0__polygon=[[-1, 10], [30, 10], [30, 20]]))
    assert e.where == "obstacles[0] (id 'press-1').polygon[0]"


def test_unknown_blocks():
    e = error(doc(obstacles__2__blocks="sight"))
    assert e.where == "obstacles[2] (id 'banner').blocks"
    assert "unknown value 'sight'" in e.message and "both, motion, view" in e.message


def test_duplicate_id():
    e = error(doc(obstacles__2__id="press-1"))
    assert e.where == "obstacles[2] (id 'press-1').id"
    assert "duplicate id" in e.message and "obstacles[0]" in e.message


def test_waypoint_outside_bounds():
    e = error(doc(tour={"waypoints": [[5, 5], [50, 25], [101, 45]]}))
    assert e.where == "tour.waypoints[2]"
    assert "lies outside the bounds" in e.message


def test_waypoint_inside_an_obstacle():
    e = error(doc(tour={"waypoints": [[5, 5], [20, 15], [95, 45]]}))
    assert e.where == "tour.waypoints[1]"
    assert "lies inside obstacle 'press-1'" in e.message
    e = error(doc(tour={"waypoints": [[5, 5], [40.5, 25]]}))
    assert e.where == "tour.waypoints[1]" and "motion-only obstacle 'glass'" in e.message
    # one rule for every checker: a view-only obstacle stops the guide too (it could not be seen)
    e = error(doc(tour={"waypoints": [[5, 5], [65, 11]]}))
    assert e.where == "tour.waypoints[1]" and "view-only obstacle 'banner'" in e.message
    assert "could never be seen" in e.message


def test_tour_needs_two_waypoints():
    e = error(doc(tour={"waypoints": [[5, 5]]}))
    assert e.where == "tour.waypoints" and "at least 2 points" in e.message


def test_hole_outside_shell_and_zero_area():
    e = error(doc(obstacles__0__holes=[[[50, 30], [52, 30], [52, 32]]]))
    assert e.where == "obstacles[0] (id 'press-1')" and "invalid polygon" in e.message
    e = error(doc(obstacles__0__polygon=[[10, 10], [20, 10], [30, 10]]))
    assert e.where.startswith("obstacles[0] (id 'press-1')")
    assert "self-intersecting" in e.message or "zero area" in e.message or "invalid polygon" in e.message


def test_document_level_errors():
    assert error([1, 2]).where == ""
    e = error(doc(schema="camtrack.scene/2"))
    assert e.where == "schema" and "unknown schema" in e.message
    d = doc()
    del d["bounds"]
    assert error(d).where == "bounds"
    e = error(doc(bounds=[10, 0, 5, 50]))
    assert e.where == "bounds" and "empty workspace" in e.message
    e = error(doc(obstacles__0__height=-1))
    assert e.where == "obstacles[0] (id 'press-1').height"


def test_validate_on_directly_built_scene():
    bad = Obstacle("x", np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 1.0]]))
    with pytest.raises(SceneError) as e:
        Scene("s", (0, 0, 5, 5), (bad,)).validate()
    assert e.value.where == "obstacles[0] (id 'x').polygon[1]" and "non-finite" in e.value.message

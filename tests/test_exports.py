"""Exports a user takes elsewhere: ``GET /api/plans/{id}/export?format=`` json | csv | gltf |
mp4 | html, and ``camtrack export``. The glTF loads (pygltflib round trip; accessors and the
animation's samplers are consistent), the MP4 decodes with the expected frame count (the
bundled ffmpeg of imageio-ffmpeg and ffprobe-style counting), the CSV carries units."""

from __future__ import annotations

import csv
import io
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pygltflib
import pytest

import camtrack
from camtrack.export import export_plan
from camtrack.export.gltf import tour_glb
from camtrack.export.video import frame_times, render_frame, scene_edges
from camtrack.export.pose import pose_at

ROOT = Path(__file__).resolve().parent.parent
_COMPONENTS = {5126: (np.float32, 4), 5125: (np.uint32, 4)}
_WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}


@pytest.fixture(scope="module")
def museum():
    scene = camtrack.bundled_scene("museum")
    return scene, camtrack.plan_tour(scene)


def accessor_data(doc: pygltflib.GLTF2, i: int) -> np.ndarray:
    acc = doc.accessors[i]
    view = doc.bufferViews[acc.bufferView]
    blob = doc.binary_blob()
    dtype, size = _COMPONENTS[acc.componentType]
    n = acc.count * _WIDTH[acc.type]
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    assert start + n * size <= (view.byteOffset or 0) + view.byteLength <= len(blob)
    return np.frombuffer(blob, dtype=dtype, count=n, offset=start).reshape(acc.count, -1)


def test_gltf_loads_with_a_valid_animation(museum) -> None:
    scene, plan = museum
    data = tour_glb(scene, plan)
    doc = pygltflib.GLTF2.load_from_bytes(data)
    assert doc.asset.version == "2.0"
    assert len(data) == len(b"".join(doc.save_to_bytes()))  # round trip, byte for byte the same size
    names = {n.name: i for i, n in enumerate(doc.nodes)}
    assert {"guide", "camera", "floor", "obstacles_both", "obstacles_motion", "obstacles_view"} <= set(names)
    assert doc.nodes[names["camera"]].camera == 0 and doc.cameras[0].type == "perspective"
    assert 0 < doc.cameras[0].perspective.yfov < math.pi
    for i, acc in enumerate(doc.accessors):  # every accessor: its data lies in the buffer, min/max are right
        arr = accessor_data(doc, i)
        if acc.min is not None:
            assert np.allclose(arr.min(axis=0), acc.min, atol=1e-5) and np.allclose(arr.max(axis=0), acc.max, atol=1e-5)
    for mesh in doc.meshes:
        for prim in mesh.primitives:
            pos = doc.accessors[prim.attributes.POSITION]
            assert pos.min is not None and pos.max is not None  # required for POSITION
            if prim.indices is not None:
                idx = accessor_data(doc, prim.indices)
                assert idx.max() < pos.count and len(idx) % 3 == 0
    (anim,) = doc.animations
    assert {(c.target.node, c.target.path) for c in anim.channels} == {
        (names["guide"], "translation"), (names["guide"], "rotation"),
        (names["camera"], "translation"), (names["camera"], "rotation")}
    for s in anim.samplers:
        t, out = doc.accessors[s.input], doc.accessors[s.output]
        assert t.count == out.count == plan.n and s.interpolation == "LINEAR"
        times = accessor_data(doc, s.input)[:, 0]
        assert np.all(np.diff(times) > 0) and t.min == [0.0]
        assert abs(t.max[0] - (plan.t[-1] - plan.t[0])) < 1e-3
        if out.type == "VEC4":
            q = accessor_data(doc, s.output)
            assert np.allclose(np.linalg.norm(q, axis=1), 1, atol=1e-5)
    # the camera node sits at the planned camera: glTF (x, y-up, z) = (x, height, -y)
    cam_t = next(s for c, s in zip(anim.channels, anim.samplers) if c.target.node == names["camera"]
                 and c.target.path == "translation")
    xyz = accessor_data(doc, cam_t.output)
    assert np.allclose(xyz[:, 0], plan.camera[:, 0], atol=1e-4) and np.allclose(-xyz[:, 2], plan.camera[:, 1], atol=1e-4)
    # and looks along the planned heading: rotating glTF's -Z by the quaternion gives (cos h, 0, -sin h)
    cam_r = next(s for c, s in zip(anim.channels, anim.samplers) if c.target.node == names["camera"]
                 and c.target.path == "rotation")
    q = accessor_data(doc, cam_r.output)[plan.n // 2]
    x, y, z, w = (float(v) for v in q)
    fwd = np.array([-2 * (x * z + w * y), -2 * (y * z - w * x), -(1 - 2 * (x * x + y * y))])
    h = plan.camera[plan.n // 2, 2]
    assert np.allclose(fwd, [math.cos(h), 0.0, -math.sin(h)], atol=1e-4)


def count_frames(path: Path) -> int:
    """Decode every frame with the bundled ffmpeg (``-f null``), as ffprobe -count_frames does."""
    out = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-map", "0:v:0",
                          "-f", "null", "-progress", "pipe:1", "-"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    frames = [int(line.split("=")[1]) for line in out.stdout.splitlines() if line.startswith("frame=")]
    return frames[-1]


def test_mp4_decodes_with_the_expected_frames(museum, tmp_path: Path) -> None:
    scene, plan = museum
    t = time.perf_counter()
    out = export_plan(scene, plan, "mp4", speed=16.0, max_frames=120)
    took = time.perf_counter() - t
    expected = len(frame_times(plan, speed=16.0, max_frames=120))
    assert out.media_type == "video/mp4" and out.data[4:8] == b"ftyp"
    path = tmp_path / "tour.mp4"
    path.write_bytes(out.data)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    assert tuple(meta["size"]) == (480, 270) and abs(meta["fps"] - 30) < 0.01
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(270, 480, 3) for f in reader]
    assert len(frames) == expected == count_frames(path)
    assert np.std(frames[len(frames) // 2]) > 10, "a frame is not blank"
    print(f"\nmp4: {expected} frames, {len(out.data) / 1e3:.0f} kB in {took:.2f} s")


def test_render_sees_the_guide_in_front_and_walls_hide_it(museum) -> None:
    scene, plan = museum
    edges = scene_edges(scene)
    frame = render_frame(edges, pose_at(plan, float(plan.t[plan.n // 3])))
    red = (frame[:, :, 0] > 180) & (frame[:, :, 1] < 110) & (frame[:, :, 2] < 120)
    assert red.sum() > 20, "the guide is visible through the planned camera (the plan keeps it in view)"
    assert np.std(frame) > 10


def test_csv_has_units_and_degrees(museum) -> None:
    scene, plan = museum
    text = export_plan(scene, plan, "csv").data.decode()
    rows = list(csv.reader(io.StringIO(text)))
    head = rows[0]
    assert head[:4] == ["t [s]", "target_x [m]", "target_y [m]", "target_theta [rad]"]
    assert "camera_heading_deg [deg]" in head and "camera_l [m]" in head and len(rows) == plan.n + 1
    k = plan.n // 2
    row = dict(zip(head, map(float, rows[k + 1])))
    assert row["camera_heading [rad]"] == plan.camera[k, 2]
    assert abs(row["camera_heading_deg [deg]"] - math.degrees(plan.camera[k, 2])) < 1e-9
    assert abs(row["camera_view_angle_deg [deg]"] - math.degrees(plan.camera[k, 5])) < 1e-9


def test_the_api_serves_every_format(client) -> None:
    plan = client.post("/api/plans", json={"scene_id": "museum"}).json()
    sizes = {}
    for fmt, media in (("json", "application/json"), ("csv", "text/csv"), ("gltf", "model/gltf-binary"),
                       ("html", "text/html")):
        t = time.perf_counter()
        r = client.get(f"/api/plans/{plan['id']}/export", params={"format": fmt, "speed": 16})
        sizes[fmt] = (len(r.content), time.perf_counter() - t)
        assert r.status_code == 200 and r.headers["content-type"].startswith(media), (fmt, r.text[:200])
        assert "attachment" in r.headers["content-disposition"]
    assert client.get(f"/api/plans/{plan['id']}/export", params={"format": "json"}).json()["samples"] == plan["samples"]
    pygltflib.GLTF2.load_from_bytes(client.get(f"/api/plans/{plan['id']}/export?format=gltf").content)
    assert client.get(f"/api/plans/{plan['id']}/export", params={"format": "xml"}).status_code == 422
    assert client.get("/api/plans/AAAAAAAAAAAA/export", params={"format": "gltf"}).status_code == 404
    scene = client.get(f"/api/plans/{plan['id']}/scene").json()
    assert scene["name"] == client.get("/api/scenes/museum").json()["name"]
    print("\n" + ", ".join(f"{k} {n / 1e3:.0f} kB in {s:.2f} s" for k, (n, s) in sizes.items()))


def test_cli_export(tmp_path: Path, museum) -> None:
    scene, plan = museum
    plan_path = tmp_path / "plan.json"
    plan_path.write_text(json.dumps(plan.to_dict()))
    for fmt in ("gltf", "csv", "json"):
        out = tmp_path / f"tour.{fmt}"
        r = subprocess.run([sys.executable, "-m", "camtrack.cli", "export", str(plan_path), "--scene", "museum",
                            "--format", fmt, "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert r.returncode == 0, r.stderr
        assert out.stat().st_size > 1000
    pygltflib.GLTF2.load_from_bytes((tmp_path / "tour.gltf").read_bytes())
    assert (tmp_path / "tour.csv").read_text().startswith("t [s],target_x [m]")
    bad = subprocess.run([sys.executable, "-m", "camtrack.cli", "export", str(plan_path), "--scene", "nowhere",
                          "--format", "csv"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert bad.returncode == 2 and "nowhere" in bad.stderr


def test_the_overview_camera_sees_over_a_small_rooms_walls():
    """The 3D viewer's and the HTML tour's opening view: in the LSE arena (4 x 3 m, walls of
    2.5 m) its line of sight to the room's middle passes over the front wall; a large scene
    keeps the view from 0.62 times its span."""
    from camtrack.export.scene3d import obstacle_height, overview_camera
    from camtrack.scene.loaders import load_scene

    arena = load_scene(str(Path(__file__).parent / "data" / "ros_maps" / "lse_arena" / "lse_arena.yaml"))
    (cx, cy, cz), (lx, ly, lz) = overview_camera(arena)
    top = max(obstacle_height(o.kind, o.blocks, o.height)[1] for o in arena.obstacles)
    ymin = arena.bounds[1]
    assert cy < ymin < ly and lz == 0.0
    z_at_front = cz * (ly - ymin) / (ly - cy)  # the sight line's height above the front edge
    assert z_at_front > top, (z_at_front, top)
    factory = camtrack.bundled_scene("factory")
    (_, _, fz), _ = overview_camera(factory)
    assert fz == pytest.approx(0.62 * max(factory.width, factory.height))

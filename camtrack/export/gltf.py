"""The tour as glTF 2.0 (binary ``.glb``) for Blender, Unity or three.js.

- the obstacles as meshes (one per group: walls, glass, banners, unknown space), a floor;
- the guide's and the camera's paths as line strips;
- the guide as an animated marker node (``guide``: a wedge pointing along its heading);
- the camera as an animated node (``camera``) carrying a perspective glTF camera with the
  plan's field of view, at eye height, looking along the planned heading;
- one animation (``tour``), linear, with the plan's sample times as its input.

glTF is Y-up: a scene point (x, y) at height z becomes (x, z, -y).
"""

from __future__ import annotations

import math

import numpy as np
import pygltflib as g

from camtrack.export.scene3d import EYE_HEIGHT, GROUP_STYLE, obstacle_meshes, scene_scale
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["tour_glb", "y_up"]

_FLOAT, _UINT = 5126, 5125
_ARRAY, _ELEMENTS = 34962, 34963
_COLOURS = {"guide": (0.82, 0.29, 0.36, 1.0), "camera": (0.18, 0.53, 0.67, 1.0), "floor": (0.93, 0.93, 0.9, 1.0)}


def y_up(xyz: np.ndarray) -> np.ndarray:
    """Scene (x, y, z-up) to glTF (x, y-up, z = -y)."""
    xyz = np.asarray(xyz, dtype=np.float32)
    return np.column_stack([xyz[:, 0], xyz[:, 2], -xyz[:, 1]]).astype(np.float32)


def _yaw_quat(a: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) about glTF's +Y by ``a``, sign-continuous for slerp."""
    q = np.column_stack([np.zeros_like(a), np.sin(a / 2), np.zeros_like(a), np.cos(a / 2)]).astype(np.float32)
    for k in range(1, len(q)):
        if float(np.dot(q[k], q[k - 1])) < 0:
            q[k] = -q[k]
    return q


class _Builder:
    def __init__(self) -> None:
        self.doc = g.GLTF2(asset=g.Asset(version="2.0", generator="camtrack"), scene=0, scenes=[g.Scene(nodes=[])])
        self.blob = bytearray()

    def accessor(self, data: np.ndarray, type_: str, *, target: int | None = None, bounds: bool = True) -> int:
        data = np.ascontiguousarray(data)
        comp = _UINT if data.dtype == np.uint32 else _FLOAT
        data = data.astype(np.uint32 if comp == _UINT else np.float32)
        while len(self.blob) % 4:
            self.blob.append(0)
        offset = len(self.blob)
        self.blob += data.tobytes()
        self.doc.bufferViews.append(g.BufferView(buffer=0, byteOffset=offset, byteLength=data.nbytes, target=target))
        rows = data.reshape(len(data), -1)
        acc = g.Accessor(bufferView=len(self.doc.bufferViews) - 1, componentType=comp, count=len(rows), type=type_)
        if bounds and len(rows):
            acc.min = [float(v) for v in rows.min(axis=0)]
            acc.max = [float(v) for v in rows.max(axis=0)]
        self.doc.accessors.append(acc)
        return len(self.doc.accessors) - 1

    def material(self, name: str, rgba: tuple[float, float, float, float]) -> int:
        blend = "BLEND" if rgba[3] < 1 else "OPAQUE"
        self.doc.materials.append(g.Material(name=name, doubleSided=True, alphaMode=blend,
                                             pbrMetallicRoughness=g.PbrMetallicRoughness(
                                                 baseColorFactor=list(rgba), metallicFactor=0.0,
                                                 roughnessFactor=0.9)))
        return len(self.doc.materials) - 1

    def mesh(self, name: str, verts: np.ndarray, faces: np.ndarray | None, material: int, mode: int = 4) -> int:
        pos = self.accessor(y_up(verts), "VEC3", target=_ARRAY)
        idx = None if faces is None else self.accessor(faces.reshape(-1).astype(np.uint32), "SCALAR",
                                                         target=_ELEMENTS, bounds=False)
        prim = g.Primitive(attributes=g.Attributes(POSITION=pos), indices=idx, material=material, mode=mode)
        self.doc.meshes.append(g.Mesh(name=name, primitives=[prim]))
        return len(self.doc.meshes) - 1

    def node(self, name: str, *, root: bool = True, **kw) -> int:
        self.doc.nodes.append(g.Node(name=name, **kw))
        i = len(self.doc.nodes) - 1
        if root:
            self.doc.scenes[0].nodes.append(i)
        return i

    def glb(self) -> bytes:
        self.doc.buffers = [g.Buffer(byteLength=len(self.blob))]
        self.doc.set_binary_blob(bytes(self.blob))
        return b"".join(self.doc.save_to_bytes())


def _wedge(r: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """A prism pointing +x (the guide's marker): a triangle of side ~2r extruded to h."""
    tri = np.array([[1.6 * r, 0.0], [-r, 0.9 * r], [-r, -0.9 * r]])
    v = np.vstack([np.column_stack([tri, np.zeros(3)]), np.column_stack([tri, np.full(3, h)])])
    f = np.array([[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]])
    return v, f.astype(np.uint32)


def _static(b: _Builder, scene: Scene, plan: Plan) -> None:
    xmin, ymin, xmax, ymax = scene.bounds
    floor = np.array([[xmin, ymin, 0.0], [xmax, ymin, 0.0], [xmax, ymax, 0.0], [xmin, ymax, 0.0]])
    b.node("floor", mesh=b.mesh("floor", floor, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32),
                                b.material("floor", _COLOURS["floor"])))
    for group, (v, f) in obstacle_meshes(scene).items():
        rgb, opacity = GROUP_STYLE[group]
        mat = b.material(f"obstacles_{group}", (*(c / 255 for c in rgb), 1.0 if opacity is None else opacity))
        b.node(f"obstacles_{group}", mesh=b.mesh(f"obstacles_{group}", v, f, mat))
    if plan.n >= 2:
        for name, xy in (("guide_path", plan.target[:, :2]), ("camera_path", plan.camera[:, :2])):
            pts = np.column_stack([xy, np.full(len(xy), 0.05)])
            b.node(name, mesh=b.mesh(name, pts, None, b.material(name, _COLOURS[name.split("_")[0]]), mode=3))


def tour_glb(scene: Scene, plan: Plan, *, aspect: float = 16 / 9) -> bytes:
    """The tour as a binary glTF 2.0 file (see the module docstring)."""
    b = _Builder()
    _static(b, scene, plan)
    s = scene_scale(scene)
    r = max(plan.params.guide_radius, 0.25 * s)
    gv, gf = _wedge(r, 1.7 * s)
    guide = b.node("guide", mesh=b.mesh("guide", gv, gf, b.material("guide", _COLOURS["guide"])))
    fov_h = math.radians(plan.params.fov_half_angle_deg)
    yfov = float(min(2 * math.atan(math.tan(fov_h) / aspect), 3.0))
    b.doc.cameras.append(g.Camera(name="camera", type="perspective",
                                  perspective=g.Perspective(yfov=yfov, aspectRatio=aspect, znear=0.05)))
    camera = b.node("camera", camera=0)
    if plan.n == 0:
        return b.glb()
    times = plan.t.astype(np.float32) - np.float32(plan.t[0])
    t_in = b.accessor(times, "SCALAR")
    g_pos = b.accessor(y_up(np.column_stack([plan.target[:, :2], np.zeros(plan.n)])), "VEC3")
    g_rot = b.accessor(_yaw_quat(plan.target[:, 2]), "VEC4")
    c_pos = b.accessor(y_up(np.column_stack([plan.camera[:, :2], np.full(plan.n, EYE_HEIGHT)])), "VEC3")
    c_rot = b.accessor(_yaw_quat(plan.camera[:, 2] - math.pi / 2), "VEC4")
    samplers = [g.AnimationSampler(input=t_in, output=out, interpolation="LINEAR") for out in (g_pos, g_rot,
                                                                                               c_pos, c_rot)]
    channels = [g.AnimationChannel(sampler=i, target=g.AnimationChannelTarget(node=node, path=path))
                for i, (node, path) in enumerate(((guide, "translation"), (guide, "rotation"),
                                                  (camera, "translation"), (camera, "rotation")))]
    b.doc.animations.append(g.Animation(name="tour", samplers=samplers, channels=channels))
    first = b.doc.nodes
    first[guide].translation = [float(v) for v in y_up(np.array([[plan.target[0, 0], plan.target[0, 1], 0.0]]))[0]]
    first[camera].translation = [float(v) for v in y_up(np.array([[plan.camera[0, 0], plan.camera[0, 1],
                                                                  EYE_HEIGHT]]))[0]]
    first[camera].rotation = [float(v) for v in _yaw_quat(np.array([plan.camera[0, 2] - math.pi / 2]))[0]]
    return b.glb()

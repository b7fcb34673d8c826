"""The ``camtrack`` command line.

Exit codes: 0 a plan (or a valid plan for ``validate``), 3 an infeasible or timed-out plan
(still written), 2 invalid input (one line on stderr naming what is wrong), 1 an invalid
plan for ``validate``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from camtrack.bundled import bundled_scene, bundled_scenes
from camtrack.defaults import across_tour, scene_defaults, scene_scale
from camtrack.errors import FieldError
from camtrack.plan import Plan
from camtrack.planner import DEFAULT_PLANNER, PLANNERS
from camtrack.request import FITTED, PlanRequest
from camtrack.scene import Scene
from camtrack.scene.loaders import load_scene
from camtrack.specs import param_specs
from camtrack.termination import Termination
from camtrack.validate import validate_plan

__all__ = ["main", "readable_json"]


class _Progress:
    """A one-line progress bar on a terminal's stderr, shown only for long plans."""

    def __init__(self, label: str, *, stream=None, delay: float = 0.3) -> None:
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self.label = label
        self.t0 = time.monotonic()
        self.delay = delay
        self.shown = False

    def __call__(self, fraction: float) -> None:
        if not self.enabled or time.monotonic() - self.t0 < self.delay:
            return
        width = 30
        n = int(round(max(0.0, min(1.0, fraction)) * width))
        self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (width - n)}] {fraction * 100:5.1f}%")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\r" + " " * 60 + "\r")
            self.stream.flush()


def _fail(msg: str) -> int:
    print(f"camtrack: error: {msg}", file=sys.stderr)
    return 2


def _read_json(path: str) -> Any:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None


def _lookup(scene_id: str) -> Scene | None:
    return bundled_scene(scene_id)


def _summary(plan, units: str = "units") -> str:
    s = plan.stats
    line = (f"{plan.status}: {plan.n} samples over {plan.t[-1] if plan.n else 0:.1f} s, planner {plan.planner}, "
            f"cost {s.cost:.1f}, camera path {s.camera_path_length:.1f} {units}, max speed "
            f"{s.max_camera_speed:.2f} {units}/s; planned in {s.planning_ms:.1f} ms (guide {s.guide_ms:.1f}, "
            f"tracking {s.tracking_ms:.1f}, post {s.postprocess_ms:.1f}); {s.expanded} expanded, "
            f"{s.generated} generated")
    for f in plan.fitted:
        line += f"\n  fitted: {f['message']}"
    if plan.failure is not None:
        line += f"\n  {plan.failure.message}"
        sug = plan.failure.suggestion
        if sug:
            line += f"\n  suggestion: {sug['message']} (try --param {sug['param']}={sug['value']:g})"
    return line


#: The deadline of ``camtrack plan`` unless ``--deadline`` gives another (s).
DEFAULT_DEADLINE_S = 60.0
#: ``--waypoints across``: a tour across the scene's largest open area (:func:`camtrack.defaults.across_tour`).
ACROSS = "across"


def _value(text: str) -> Any:
    """A ``--param`` / ``--weights`` value: JSON (numbers, true, null, [a, b]), ``a,b`` for a
    pair, ``none`` for null, else the text itself (a choice such as ``single``)."""
    t = text.strip()
    if t.lower() in ("none", "null"):
        return None
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    if "," in t and not t.startswith("["):
        t = f"[{t}]"
    try:
        return json.loads(t)
    except json.JSONDecodeError:
        return text.strip()


def _assignments(items: list[str] | None, option: str) -> dict[str, Any]:
    """``["l_min=2", "v_max=3"]`` (each may also hold several, comma- or space-separated
    for weights) as a dict; a malformed item is a ValueError naming ``option``."""
    out: dict[str, Any] = {}
    for item in items or []:
        parts = item.split() if option == "--weights" else [item]
        if option == "--weights" and len(parts) == 1 and item.count("=") > 1:
            parts = item.split(",")
        for part in parts:
            name, eq, value = part.partition("=")
            if not eq or not name.strip() or not value.strip():
                raise ValueError(f"{option} {part!r}: expected NAME=VALUE")
            out[name.strip()] = _value(value)
    return out


def _waypoints(text: str) -> list[list[float]]:
    """``"x,y x,y ..."`` (or ``;``-separated) as ``[[x, y], ...]``."""
    out = []
    for k, pair in enumerate(text.replace(";", " ").split()):
        xs = pair.split(",")
        try:
            if len(xs) != 2:
                raise ValueError
            out.append([float(xs[0]), float(xs[1])])
        except ValueError:
            raise ValueError(f"--waypoints: point {k + 1} {pair!r} is not x,y") from None
    if len(out) < 2:
        raise ValueError(f"--waypoints: need at least 2 points \"x,y x,y ...\", got {len(out)}")
    return out


def _named(e: FieldError, params: dict[str, Any], weights: dict[str, Any]) -> str:
    """A field error, naming the command-line option when the field came from one."""
    head, _, rest = e.where.partition(".")
    name = rest.split(".")[0].split("[")[0]
    if head == "params" and name in params:
        return f"--param {name}={params[name]}: {e.message}"
    if head == "weights" and name in weights:
        return f"--weights {name}={weights[name]}: {e.message}"
    if head == "waypoints":
        return f"--waypoints: {e.message}"
    return str(e)


def _plan_doc(args: argparse.Namespace, params: dict[str, Any], weights: dict[str, Any]) -> dict[str, Any] | None:
    """The plan request of the command line: ``--request``'s, or SCENE's; the options over it."""
    if args.request:
        doc = _read_json(args.request)
        if not isinstance(doc, dict):
            raise ValueError(f"{args.request}: a plan request must be a JSON object")
    elif args.scene:
        scene = _lookup(args.scene) if not Path(args.scene).exists() else load_scene(args.scene)
        if scene is None:
            return None
        doc = {"scene": scene.to_dict()}
    else:
        raise ValueError("give a SCENE or --request REQUEST.json")
    if args.waypoints is not None and args.waypoints.strip() == ACROSS:
        if args.request:
            raise ValueError(f"--waypoints {ACROSS}: give a SCENE, not --request")
        wps = across_tour(scene)
        if wps is None:
            raise ValueError(f"--waypoints {ACROSS}: {args.scene} has no open area wide enough for a guide")
        doc["waypoints"] = wps.tolist()
    elif args.waypoints is not None:
        doc["waypoints"] = _waypoints(args.waypoints)
    if params:
        doc["params"] = {**(doc.get("params") or {}), **params}
    if weights:
        doc["weights"] = {**(doc.get("weights") or {}), **weights}
    if args.planner:
        doc["planner"] = args.planner
    return doc


def readable_json(doc: dict) -> str:
    """``doc`` as JSON with a line per member, and a line per item of a member that is a
    list of objects (a plan's samples, a scene's obstacles): readable and diffable, and
    written by json's C encoder (``indent`` takes its pure-Python one: 30 ms for a plan of
    515 samples, as long as the search).

    >>> print(readable_json({"a": 1, "b": [{"c": 2}, {"c": 3}], "d": [1, 2]}))
    {
     "a": 1,
     "b": [
      {"c": 2},
      {"c": 3}
     ],
     "d": [1, 2]
    }
    """
    lines = []
    for key, value in doc.items():
        head = f" {json.dumps(key)}: "
        if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            lines.append(head + "[\n" + ",\n".join("  " + json.dumps(v) for v in value) + "\n ]")
        else:
            lines.append(head + json.dumps(value))
    return "{\n" + ",\n".join(lines) + "\n}" if lines else "{}"


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan SCENE's tour (or ``--waypoints``) or a request document, the options over it."""
    try:
        params = _assignments(args.param, "--param")
        weights = _assignments(args.weights, "--weights")
        if args.deadline is not None and not args.deadline > 0:
            raise ValueError(f"--deadline {args.deadline:g}: must be > 0 seconds")
    except ValueError as e:
        return _fail(str(e))
    try:
        doc = _plan_doc(args, params, weights)
        if doc is None:
            return _fail(f"{args.scene}: no such file or bundled scene")
        req = PlanRequest.from_dict(doc, scene_lookup=_lookup)
        progress = _Progress("planning")
        stop = Termination.after(args.deadline if args.deadline is not None else DEFAULT_DEADLINE_S)
        try:
            plan = req.run(progress=progress, deadline=stop)
        finally:
            progress.close()
    except FieldError as e:
        return _fail(_named(e, params, weights))
    except ValueError as e:
        return _fail(str(e))
    text = json.dumps(plan.to_dict()) if args.compact else readable_json(plan.to_dict())
    if args.out:
        Path(args.out).write_text(text + "\n", encoding="utf-8")
    else:
        sys.stdout.write(text + "\n")
    if not args.quiet:
        print(_summary(plan, req.scene.units or "units"), file=sys.stderr)
    return 0 if plan.status == "ok" else 3


def cmd_validate(args: argparse.Namespace) -> int:
    """Validate PLAN in SCENE: against ``--request``'s limits and waypoints when given (its
    scene must be SCENE), else against the plan's own (and say so)."""
    params = waypoints = None
    try:
        scene = _lookup(args.scene) if not Path(args.scene).exists() else load_scene(args.scene)
        if scene is None:
            return _fail(f"{args.scene}: no such file or bundled scene")
        plan = Plan.from_dict(_read_json(args.plan))
        if args.request:
            req = PlanRequest.from_dict(_read_json(args.request), scene_lookup=bundled_scene)
            if req.scene.sha256 != scene.sha256:
                named = f"scene_id {req.scene_id!r}" if req.scene_id is not None else "an inline scene"
                return _fail(f"{args.request}: the request names {named} ({req.scene.name!r}, sha256 "
                             f"{req.scene.sha256[:12]}...), not {args.scene} ({scene.name!r}, sha256 "
                             f"{scene.sha256[:12]}...)")
            params = req.params
            waypoints = req.waypoints if req.waypoints is not None else req.scene.tour.waypoints
    except (FieldError, ValueError) as e:
        return _fail(str(e))
    report = validate_plan(scene, plan, params, waypoints=waypoints)
    if params is None:
        print(f"{args.plan}: no --request: checking against the plan's own limits and waypoints, "
              f"as the plan states them")
    else:
        print(f"{args.plan}: checking against the limits and waypoints of {args.request}")
    print(f"{args.plan}: plan status {plan.status}; " + report.summary())
    return 0 if report.ok else 1


def cmd_scenes(args: argparse.Namespace) -> int:
    """List the bundled scenes; with ``--defaults SCENE``, the parameters SCENE is planned
    with when a request gives none, with their units."""
    if args.defaults:
        try:
            scene = _lookup(args.defaults) if not Path(args.defaults).exists() else load_scene(args.defaults)
        except (FieldError, ValueError) as e:
            return _fail(str(e))
        if scene is None:
            return _fail(f"{args.defaults}: no such file or bundled scene")
        scale = scene_scale(scene)
        kind = "metric: human scale" if scale.metric else f"unit-less: the paper's set x {scale.factor:g}"
        print(f"{scene.name}: {scene.width:g} x {scene.height:g} {scene.units} ({kind}); defaults:")
        resolved = scene_defaults(scene).resolved()
        for spec in param_specs(scene):
            if spec.group == "weights":
                continue
            value = getattr(resolved, spec.name)
            shown = f"{value:.4g}" if isinstance(value, float) else json.dumps(
                list(value) if isinstance(value, tuple) else value)
            derived = (" (fitted to a tour it cannot follow, unless given)" if spec.name in FITTED
                       else " (derived)" if spec.name in ("dt", "dp") and spec.default is None else "")
            unit = f" {spec.unit}" if spec.unit and value is not None else ""
            print(f"  {spec.name:20s} {shown}{unit}{derived}")
        return 0
    for sid, s in bundled_scenes().items():
        tour = f"{len(s.tour.waypoints)} waypoints" if s.tour else "no tour"
        print(f"{sid:16s} {s.width:g} x {s.height:g} {s.units}, {len(s.obstacles)} obstacles, {tour}: {s.description}")
    return 0


def cmd_import(args: argparse.Namespace) -> int:
    """Convert a layout map to a scene document; the import summary goes to stderr."""
    try:
        scen = None
        if args.scen:
            try:
                scen = Path(args.scen).read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as e:
                return _fail(f"{args.scen}: cannot read the .scen file: {getattr(e, 'strerror', None) or e}")
        level: int | str | None = args.level
        if level is not None and level.strip().lstrip("-").isdigit():
            level = int(level)
        scene = load_scene(args.map, scen=scen, level=level)
    except (FieldError, ValueError) as e:
        return _fail(str(e))
    text = readable_json(scene.to_dict())
    if args.out:
        Path(args.out).write_text(text + "\n", encoding="utf-8")
    else:
        sys.stdout.write(text + "\n")
    summary = scene.extra.get("import") if isinstance(scene.extra.get("import"), dict) else {}
    res = f", resolution {scene.resolution:g} {scene.units}" if scene.resolution is not None else ""
    tour = (f", tour of {len(scene.tour.waypoints)} waypoints" if scene.tour is not None
            else f", no tour (plan one with --waypoints \"x,y x,y ...\" or --waypoints {ACROSS})")
    print(f"imported {args.map} ({summary.get('format', 'scene')}): {len(scene.obstacles)} obstacles in "
          f"{scene.width:g} x {scene.height:g} {scene.units}{res}{tour}", file=sys.stderr)
    counts = [f"{k} {v}" for k, v in summary.items()
              if isinstance(v, int) and not isinstance(v, bool) and k not in ("resolution",)]
    details = [f"{k} {v}" for k, v in summary.items() if isinstance(v, str) and k not in ("format", "units")]
    if counts or details:
        print("  " + ", ".join(details + counts), file=sys.stderr)
    for w in summary.get("warnings") or []:
        print(f"  warning: {w}", file=sys.stderr)
    return 0


def cmd_export(args: argparse.Namespace) -> int:

    from camtrack.export import export_plan

    try:
        scene = _lookup(args.scene) if not Path(args.scene).exists() else load_scene(args.scene)
        if scene is None:
            return _fail(f"{args.scene}: no such file or bundled scene")
        doc = _read_json(args.plan)
        plan = Plan.from_dict(doc)
        out = export_plan(scene, plan, args.format, name=Path(args.plan).stem, doc=doc, speed=args.speed)
    except (FieldError, ValueError) as e:
        return _fail(str(e))
    target = Path(args.out) if args.out else Path(out.filename)
    target.write_bytes(out.data)
    print(f"wrote {target} ({len(out.data)} bytes, {args.format})", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="camtrack", description="Plan virtual-camera tours (Li & Yu, ICRA 1999).")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan a scene's default tour (or --waypoints), or a request document; "
                                    "parameters not given come from the scene's defaults (camtrack scenes --defaults)")
    p.add_argument("scene", nargs="?", help="a scene file (any imported format) or a bundled scene id")
    p.add_argument("--request", help="a plan request document (JSON)")
    p.add_argument("--waypoints", help='the tour: "x,y x,y ..." in scene units, or "across" (from one end of the '
                                       'largest open area to the other); default: the scene\'s tour')
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a planning parameter, e.g. l_min=2 (repeatable; grid=256,256, dt=none)")
    p.add_argument("--weights", action="append", metavar="NAME=VALUE",
                   help="cost weights, e.g. direction=100 (repeatable, or several space-separated)")
    p.add_argument("--deadline", type=float, metavar="SECONDS",
                   help=f"stop planning after this long (status timeout, exit 3; default {DEFAULT_DEADLINE_S:g})")
    p.add_argument("--out", help="write the plan here (default: stdout)")
    p.add_argument("--planner", choices=list(PLANNERS),
                   help=f"override the planner (default: the request's, else {DEFAULT_PLANNER})")
    p.add_argument("--compact", action="store_true", help="write compact JSON")
    p.add_argument("--quiet", action="store_true", help="no summary on stderr")
    p.set_defaults(func=cmd_plan)
    v = sub.add_parser("validate", help="check a plan against its scene exactly, at every instant")
    v.add_argument("scene", help="a scene file (any imported format) or a bundled scene id")
    v.add_argument("plan", help="a camtrack.plan/1 document")
    v.add_argument("--request", help="check against this request's params and waypoints (its scene must be SCENE); "
                                     "default: the plan's own")
    v.set_defaults(func=cmd_validate)
    s = sub.add_parser("scenes", help="list the bundled scenes, or a scene's default parameters")
    s.add_argument("--defaults", metavar="SCENE", help="print the parameters SCENE (a bundled id or a scene file) "
                                                      "is planned with when none are given, with units")
    s.set_defaults(func=cmd_scenes)
    i = sub.add_parser("import", help="convert a layout map (ROS YAML, MovingAI .map, HouseExpo, GeoJSON, IMDF .zip "
                                      "or folder, USC JSON) to camtrack.scene/1; the import summary goes to stderr")
    i.add_argument("map")
    i.add_argument("--out", help="write the scene here (default: stdout)")
    i.add_argument("--scen", help="MovingAI .scen file: its longest problem with clearance becomes the tour")
    i.add_argument("--level", help="IMDF level: an ordinal (default 0, the ground level) or a level id")
    i.set_defaults(func=cmd_import)
    e = sub.add_parser("export", help="export a plan: json, csv (with units), gltf (glTF 2.0), mp4 (through the "
                                      "camera) or html (the standalone 3D tour)")
    e.add_argument("plan", help="a camtrack.plan/1 document")
    e.add_argument("--scene", required=True, help="the plan's scene: a scene file or a bundled scene id")
    e.add_argument("--format", required=True, choices=["json", "csv", "gltf", "mp4", "html"])
    e.add_argument("--out", help="the file to write (default: the plan's name with the format's extension)")
    e.add_argument("--speed", type=float, default=4.0, help="playback speed of mp4 and html (x real time)")
    e.set_defaults(func=cmd_export)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())

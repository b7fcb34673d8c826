"""Golden plans: fingerprints of the plans every bundled scene gets, kept in
``tests/data/golden/plans.json`` and compared by ``tests/test_golden.py``.

A fingerprint holds what must not change when the code is reorganised: the status, the
sample count, the search's expansion counts, the cost, the failure, per-column moments of
the samples and every 16th sample in full. Floats are compared to 1e-9 (relative), so a
last-bit difference in a library's ``cos`` on another CPU is not a change, but a moved
sample is.

Regenerate (only when a change of plans is intended and said so in the commit)::

    python tests/_golden.py --write
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "data" / "golden" / "plans.json"

PAPER_CASES = {
    "b-distance": {"time": 1000, "direction": 0, "distance": 100, "movement": 0},
    "c-direction": {"time": 1000, "direction": 100, "distance": 0, "movement": 0},
    "d-movement": {"time": 1000, "direction": 0, "distance": 0, "movement": 100},
}
PLANNERS = ("beam", "bfp", "optimal")
#: Variants beyond the grid of scenes x weightings x planners, each over another code path.
EXTRA = {
    "paper-fig4/b-distance/bfp/single-queue": ("paper-fig4", "b-distance", "bfp", {"queue": "single"}),
    "factory/c-direction/bfp/table": ("factory", "c-direction", "bfp", {"legality": "table"}),
    "museum/d-movement/bfp/no-smoothing": ("museum", "d-movement", "bfp", {"smoothing": False}),
    # the paper's configuration: the search's path and the lazy view angle
    "paper-fig4/c-direction/bfp/paper-config": ("paper-fig4", "c-direction", "bfp",
                                                {"smooth_motion": False, "framing": "lazy"}),
    "factory/b-distance/optimal/paper-config": ("factory", "b-distance", "optimal",
                                                {"smooth_motion": False, "framing": "lazy"}),
}
#: Replans (scene, case, planner, from_t, new weights).
REPLANS = {
    "museum/b-distance/bfp/replan": ("museum", "b-distance", "bfp", 20.0, "c-direction"),
    "factory/d-movement/optimal/replan": ("factory", "d-movement", "optimal", 15.0, "b-distance"),
}


def fingerprint(plan) -> dict:
    """What a plan must keep: discrete figures exactly, floats to 1e-9 (a case whose input is
    refused: the error)."""
    if isinstance(plan, Exception):
        return {"error": f"{type(plan).__name__}: {plan}"}
    cols = np.column_stack([plan.t, plan.target, plan.camera]) if plan.n else np.zeros((0, 10))
    w = (np.arange(len(cols)) + 1.0) / max(len(cols), 1)
    s = plan.stats
    return {
        "status": plan.status,
        "n": int(plan.n),
        "expanded": int(s.expanded),
        "generated": int(s.generated),
        "smoothed_segments": int(s.smoothed_segments),
        "cost": float(s.cost),
        "camera_path_length": float(s.camera_path_length),
        "failure": None if plan.failure is None else {"time_index": plan.failure.time_index,
                                                      "reasons": dict(plan.failure.reasons)},
        "sum": cols.sum(axis=0).tolist(),
        "wsum": (cols * w[:, None]).sum(axis=0).tolist(),
        "sumsq": (cols ** 2).sum(axis=0).tolist(),
        "every16": cols[::16].tolist(),
    }


def cases() -> dict:
    """Every golden case id -> a zero-argument function that plans it."""
    import camtrack
    from camtrack import Params, Weights

    out = {}
    for sid in sorted(camtrack.bundled_scenes()):
        for case in PAPER_CASES:
            for planner in PLANNERS:
                out[f"{sid}/{case}/{planner}"] = (sid, case, planner, {})
    out.update(EXTRA)

    def make(sid, case, planner, overrides):
        def run():
            scene = camtrack.bundled_scene(sid)
            params = None
            if overrides:
                base = dict(scene.tour.params) if scene.tour is not None else {}
                params = Params.from_dict({**base, **overrides})
            try:
                return camtrack.plan_tour(scene, weights=Weights(**PAPER_CASES[case]), planner=planner, params=params)
            except camtrack.SceneError as e:  # e.g. a real map the guide cannot pass under the default radii
                return e
        return run

    def make_replan(sid, case, planner, from_t, new_case):
        def run():
            scene = camtrack.bundled_scene(sid)
            plan = camtrack.plan_tour(scene, weights=Weights(**PAPER_CASES[case]), planner=planner)
            return camtrack.replan(scene, plan, from_t, weights=Weights(**PAPER_CASES[new_case]))
        return run

    fns = {cid: make(*spec) for cid, spec in out.items()}
    fns.update({cid: make_replan(*spec) for cid, spec in REPLANS.items()})
    return fns


def outcome(run) -> dict:
    """The fingerprint of the plan ``run()`` makes, or ``{"error": message}`` when planning
    refuses the tour (a bundled scene whose tour cannot be planned)."""
    from camtrack.errors import FieldError
    from camtrack.tracking.proof import forget_shared_verdicts

    forget_shared_verdicts()  # the search's counts as from scratch (the optimal planner's rounds reuse earlier ones')
    try:
        return fingerprint(run())
    except FieldError as e:
        return {"error": str(e)}


def compare(want: dict, got: dict, *, rtol: float = 1e-9) -> list[str]:
    """Differences between two fingerprints, in words (empty: the same plan)."""
    if "error" in want or "error" in got:
        return [] if want == got else [f"outcome: {want.get('error', 'a plan')!r} -> {got.get('error', 'a plan')!r}"]
    diffs = []
    for key in ("status", "n", "expanded", "generated", "smoothed_segments", "failure"):
        if want[key] != got[key]:
            diffs.append(f"{key}: {want[key]!r} -> {got[key]!r}")
    for key in ("cost", "camera_path_length", "sum", "wsum", "sumsq", "every16"):
        a, b = np.asarray(want[key], dtype=float), np.asarray(got[key], dtype=float)
        if a.shape != b.shape:
            diffs.append(f"{key}: shape {a.shape} -> {b.shape}")
            continue
        scale = np.maximum(1.0, np.abs(a))
        bad = np.abs(a - b) > rtol * scale
        if np.any(bad):
            diffs.append(f"{key}: {int(bad.sum())} values differ, worst {float(np.max(np.abs(a - b))):.3g}")
    return diffs


def main(argv: list[str]) -> int:
    if "--write" not in argv:
        print(__doc__)
        return 2
    sys.path.insert(0, str(ROOT))
    doc = {}
    for cid, run in cases().items():
        doc[cid] = outcome(run)
        if "error" in doc[cid]:
            print(f"{cid}: refused: {doc[cid]['error']}", file=sys.stderr)
        else:
            print(f"{cid}: {doc[cid]['status']} n={doc[cid]['n']} cost={doc[cid]['cost']:.3f}", file=sys.stderr)
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(doc, indent=0, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

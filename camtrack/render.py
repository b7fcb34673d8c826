"""Draw a scene and a plan to a PNG (matplotlib, an optional dependency: ``pip install camtrack[bench]``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from camtrack.geometry import cone_triangles
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["BLOCK_COLOURS", "render_png"]

#: Fill colours by what an obstacle blocks (the page's legend uses the same).
BLOCK_COLOURS = {"both": "#4a4f57", "motion": "#7fc4e8", "view": "#e8a33d"}


def render_png(scene: Scene, plan: Plan | None, path: str | Path, *, cones_every: int = 0, title: str | None = None,
               failure_xy: np.ndarray | None = None) -> Path:
    """Write ``path``: obstacles coloured by what they block, the guide's and camera's paths,
    and (``cones_every`` > 0) every n-th visibility cone."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, PathPatch
    from matplotlib.path import Path as MPath

    xmin, ymin, xmax, ymax = scene.bounds
    w = 8.0
    h = max(3.0, w * (ymax - ymin) / (xmax - xmin))
    fig, ax = plt.subplots(figsize=(w, h + 0.6), dpi=110)
    ax.add_patch(plt.Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, lw=1.5, ec="#222"))
    for o in scene.obstacles:
        rings = [o.polygon, *o.holes]
        verts = np.vstack([np.vstack([r, r[:1]]) for r in rings])
        codes = np.concatenate([[MPath.MOVETO] + [MPath.LINETO] * (len(r) - 1) + [MPath.CLOSEPOLY] for r in rings])
        ax.add_patch(PathPatch(MPath(verts, codes), fc=BLOCK_COLOURS[o.blocks], ec="#222", lw=0.4,
                               alpha=0.9 if o.blocks == "both" else 0.75))
    if plan is not None and plan.n:
        g = plan.target
        c = plan.camera
        if cones_every > 0:
            idx = np.arange(0, plan.n, cones_every)
            tri = cone_triangles(c[idx, :2], g[idx, :2], plan.params.must_see_width)
            for t in tri:
                ax.fill(t[:, 0], t[:, 1], color="#3bb273", alpha=0.12, lw=0)
        ax.plot(g[:, 0], g[:, 1], "-", color="#d1495b", lw=2, label="guide")
        ax.plot(c[:, 0], c[:, 1], "-", color="#2e86ab", lw=1.6, label="camera")
        ax.plot(plan.waypoints[:, 0], plan.waypoints[:, 1], "o", color="#d1495b", ms=5)
        for i, wpt in enumerate(plan.waypoints):
            ax.annotate(str(i + 1), wpt, textcoords="offset points", xytext=(4, 4), fontsize=8)
    if failure_xy is not None:
        ax.plot([failure_xy[0]], [failure_xy[1]], "X", color="#c00", ms=12, label="tour becomes impossible")
    handles = [Patch(fc=BLOCK_COLOURS[b], label=f"blocks {b}") for b in ("both", "motion", "view")]
    hl = ax.get_legend_handles_labels()
    ax.legend(handles=handles + hl[0], loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=6, fontsize=8,
              frameon=False)
    ax.set_xlim(xmin - 1, xmax + 1)
    ax.set_ylim(ymin - 1, ymax + 1)
    ax.set_aspect("equal")
    ax.set_title(title or scene.name, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path

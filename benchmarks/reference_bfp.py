"""A minimal pure-Python BFP (Li & Yu, figure 2), the yardstick of ``bench_cli.py``.

Standard library only. The guide walks straight between the scene's waypoints at 1 unit/s
(dt 0.5 s); the camera's configurations are (phi, l) on a 3-degree x 1-unit grid over
[-110, 110] degrees x [12, 60]; a configuration is legal when the camera is inside the
bounds and outside every obstacle, and the segment from the camera to the guide crosses no
obstacle edge; a step moves phi and l by at most one cell and the camera by at most
v_max * dt; OPEN is ordered by (deepest time step, eq. (1)'s cost). It checks less than
camtrack (no radii, no must-see width, nothing between samples) and plans a different path;
it stands for what a few dozen lines of Python cost, process start included.

Usage: python benchmarks/reference_bfp.py SCENE.json  (prints the tour's steps and cost)
"""

import heapq
import json
import math
import sys


def cross(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def segments_cross(p, q, a, b):
    d1, d2 = cross(*a, *b, *p), cross(*a, *b, *q)
    d3, d4 = cross(*p, *q, *a), cross(*p, *q, *b)
    return (d1 > 0) != (d2 > 0) and (d3 > 0) != (d4 > 0)


def inside(pt, ring):
    x, y = pt
    odd = False
    for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1]):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            odd = not odd
    return odd


def main(path):
    scene = json.load(open(path))
    rings = [o["polygon"] for o in scene["obstacles"]]
    boxes = [(min(x for x, _ in r), min(y for _, y in r), max(x for x, _ in r), max(y for _, y in r)) for r in rings]
    wps = scene["tour"]["waypoints"]
    guide = [tuple(wps[0])]
    for (x0, y0), (x1, y1) in zip(wps, wps[1:]):
        n = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / 0.5))
        guide += [(x0 + (x1 - x0) * s / n, y0 + (y1 - y0) * s / n) for s in range(1, n + 1)]
    theta = math.radians(scene["tour"].get("heading_deg") or 0.0)
    phis = [math.radians(d) for d in range(-110, 111, 3)]
    ls = [12.0 + j for j in range(49)]
    xmin, ymin, xmax, ymax = scene["bounds"]

    def camera(k, i, j):
        gx, gy = guide[k]
        a = theta + math.pi + phis[i]
        return gx + ls[j] * math.cos(a), gy + ls[j] * math.sin(a)

    def legal(k, c):
        if not (xmin <= c[0] <= xmax and ymin <= c[1] <= ymax):
            return False
        g = guide[k]
        lo_x, hi_x, lo_y, hi_y = min(c[0], g[0]), max(c[0], g[0]), min(c[1], g[1]), max(c[1], g[1])
        for ring, (bx0, by0, bx1, by1) in zip(rings, boxes):
            if bx1 < lo_x or bx0 > hi_x or by1 < lo_y or by0 > hi_y:
                continue
            if inside(c, ring) or any(segments_cross(c, g, a, b) for a, b in zip(ring, ring[1:] + ring[:1])):
                return False
        return True

    j0, last = 8, len(guide) - 1  # l0 = 20
    heap, seen, parent, count = [], set(), {}, 0
    for i in range(len(phis)):
        for j in range(len(ls)):
            if legal(0, camera(0, i, j)):
                heapq.heappush(heap, (0, 100 * abs(ls[j] - ls[j0]), count, (0, i, j)))
                count += 1
    while heap:
        _, cost, _, node = heapq.heappop(heap)
        k, i, j = node
        if k == last:
            print(f"{last} steps, cost {cost:.1f}")
            return 0
        c = camera(k, i, j)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                nxt = (k + 1, i + di, j + dj)
                if not (0 <= nxt[1] < len(phis) and 0 <= nxt[2] < len(ls)) or nxt in seen:
                    continue
                seen.add(nxt)
                cn = camera(*nxt)
                if math.dist(c, cn) <= 6.3 * 0.5 and legal(k + 1, cn):
                    parent[nxt] = node
                    heapq.heappush(heap, (-(k + 1), cost + 100 * abs(ls[nxt[2]] - ls[j0]), count, nxt))
                    count += 1
    print("no path")
    return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

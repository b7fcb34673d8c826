// Map decorations in scene units: a "nice" grid spacing, the grid lines, the scale bar's length.
const NS = "http://www.w3.org/2000/svg";

/** The nice number (1, 2 or 5 x 10^k) nearest above `x`. */
export function nice(x) {
  if (!(x > 0)) return 1;
  const k = Math.floor(Math.log10(x)), f = x / 10 ** k;
  return (f <= 1 ? 1 : f <= 2 ? 2 : f <= 5 ? 5 : 10) * 10 ** k;
}

/** Grid lines every `step` scene units over the visible box [x0, y0, x1, y1] (scene coords),
 *  drawn into `g` with X(), Y() mapping scene to SVG coordinates. */
export function drawGrid(g, box, step, X, Y) {
  g.replaceChildren();
  const [x0, y0, x1, y1] = box;
  const parts = [];
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) parts.push(`M${X(x)},${Y(y0)}V${Y(y1)}`);
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) parts.push(`M${X(x0)},${Y(y)}H${X(x1)}`);
  if (parts.length > 400) return;
  const p = document.createElementNS(NS, "path");
  p.setAttribute("d", parts.join(""));
  p.setAttribute("class", "gridline");
  g.appendChild(p);
}

/** {units, px}: a scale bar about `targetPx` wide for `pxPerUnit` screen pixels per scene unit. */
export function scaleBar(pxPerUnit, targetPx = 90) {
  if (!(pxPerUnit > 0)) return { units: 0, px: 0 };
  const units = nice(targetPx / pxPerUnit / 1.5);
  return { units, px: units * pxPerUnit };
}

/** Ray-casting point-in-polygons (rings: [exterior, ...holes]; even-odd). */
export function insideAny(polys, p) {
  for (const rings of polys) {
    let inside = false;
    for (const ring of rings) {
      for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
        const [xi, yi] = ring[i], [xj, yj] = ring[j];
        if ((yi > p[1]) !== (yj > p[1]) && p[0] < ((xj - xi) * (p[1] - yi)) / (yj - yi) + xi) inside = !inside;
      }
    }
    if (inside) return true;
  }
  return false;
}

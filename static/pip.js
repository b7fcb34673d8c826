// Picture-in-picture: the tour seen through the planned camera, drawn on a canvas by a column
// ray caster of the extruded obstacles (walls from their bottom to their top, glass translucent,
// banners hanging, unknown space flat); the guide is a billboard hidden behind nearer walls.
const EYE = 1.6, K = 5;
const HEIGHT = { wall: 3, glass: 2.5, banner: 3.5, curtain: 3.5, pillar: 4, column: 4, machine: 2.5, rack: 4, desk: 0.8,
  table: 0.8, conveyor: 1, vitrine: 1.2, rope: 1, statue: 2.5, stairs: 1, elevator: 3, exterior: 3, water: 0.05 };
const BLOCKS = { both: 3, motion: 1.2, view: 3.5 };
const COLOUR = { both: [74, 79, 87, 1], motion: [174, 214, 241, 0.35], view: [232, 163, 61, 1], bounds: [222, 218, 208, 1] };

function span(o) {
  const top = o.height > 0 ? o.height : HEIGHT[(o.kind || "").toLowerCase()] ?? BLOCKS[o.blocks || "both"];
  return (o.blocks === "view") ? [1.8, Math.max(top, 2.8)] : [0, top];
}

export class Pip {
  constructor(canvas) { this.canvas = canvas; this.ctx = canvas.getContext("2d"); this.edges = null; this.last = 0; }

  setScene(scene) {
    const E = [];
    const add = (ring, z, c) => { for (let i = 0; i < ring.length; i++) { const a = ring[i], b = ring[(i + 1) % ring.length]; E.push([a[0], a[1], b[0], b[1], z[0], z[1], c]); } };
    for (const o of scene?.obstacles || []) {
      if ((o.kind || "").toLowerCase() === "unknown") continue;
      const c = COLOUR[o.blocks || "both"], z = span(o);
      for (const ring of [o.polygon, ...(o.holes || [])]) add(ring, z, c);
    }
    if (scene) { const [x0, y0, x1, y1] = scene.bounds; add([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], [0, 3], COLOUR.bounds); }
    this.edges = E.length <= 40000 ? E : null;
  }

  /** Draw the view from pose.camera towards its heading; fovHalf in radians; at most ~20 fps. */
  draw(pose, fovHalf, radius = 0.3, force = false) {
    const now = performance.now();
    if (!force && now - this.last < 50) return;
    this.last = now;
    const { canvas, ctx } = this, W = canvas.width, H = canvas.height;
    const sky = ctx.createLinearGradient(0, 0, 0, H);
    sky.addColorStop(0, "#c4d6e8"); sky.addColorStop(0.5, "#ecf0f4"); sky.addColorStop(0.5, "#e8e7e2"); sky.addColorStop(1, "#cecbc4");
    ctx.fillStyle = sky; ctx.fillRect(0, 0, W, H);
    if (!pose || !this.edges) return;
    const [cx, cy, hd] = pose.camera, [gx, gy] = pose.guide;
    const cols = Math.min(W, 240), cw = W / cols, tanF = Math.tan(fovHalf), f = (cols / 2) / tanF, fv = f * cw, hor = H / 2;
    const fx = Math.cos(hd), fy = Math.sin(hd), rx = gx - cx, ry = gy - cy;
    const gDepth = rx * fx + ry * fy, gLat = -rx * fy + ry * fx;
    const gX = cols / 2 - (gLat / gDepth) * f, gHalf = Math.max((radius / gDepth) * f, 0.6);
    for (let j = 0; j < cols; j++) {
      const off = Math.atan((1 - (2 * (j + 0.5)) / cols) * tanF), ang = hd + off, dx = Math.cos(ang), dy = Math.sin(ang);
      const hits = [];
      for (const e of this.edges) {
        const ex = e[2] - e[0], ey = e[3] - e[1], den = dx * ey - dy * ex;
        if (Math.abs(den) < 1e-12) continue;
        const wx = e[0] - cx, wy = e[1] - cy, t = (wx * ey - wy * ex) / den, u = (wx * dy - wy * dx) / den;
        if (t <= 1e-3 || u < 0 || u > 1) continue;
        if (hits.length < K) hits.push([t, e]); else { let m = 0; for (let q = 1; q < K; q++) if (hits[q][0] > hits[m][0]) m = q; if (t < hits[m][0]) hits[m] = [t, e]; }
      }
      hits.sort((a, b) => b[0] - a[0]);
      const guideHere = gDepth > 0.05 && Math.abs(j + 0.5 - gX) <= gHalf;
      let guideDrawn = !guideHere;
      for (const [t, e] of hits) {
        const d = t * Math.cos(off);
        if (!guideDrawn && d < gDepth) { this._guide(j, cw, gDepth, fv, hor, Math.abs(j + 0.5 - gX) <= gHalf * 0.6); guideDrawn = true; }
        const top = hor - ((e[5] - EYE) * fv) / d, bot = hor - ((e[4] - EYE) * fv) / d;
        const ex = e[2] - e[0], ey = e[3] - e[1], n = Math.hypot(ex, ey) || 1;
        const lam = 0.55 + 0.45 * Math.abs((ex / n) * dy - (ey / n) * dx), fog = Math.max(0.35, Math.min(1, 1 - d / 120));
        const c = e[6].slice(0, 3).map((v) => Math.round(v * lam * fog + 235 * (1 - fog)));
        ctx.fillStyle = `rgba(${c[0]},${c[1]},${c[2]},${e[6][3]})`;
        ctx.fillRect(j * cw, top, cw + 0.6, bot - top);
      }
      if (!guideDrawn) this._guide(j, cw, gDepth, fv, hor, Math.abs(j + 0.5 - gX) <= gHalf * 0.6);
    }
  }

  _guide(j, cw, depth, f, hor, head) {
    const { ctx } = this;
    const y = (z) => hor - ((z - EYE) * f) / depth;
    ctx.fillStyle = "#d1495b"; ctx.fillRect(j * cw, y(1.25), cw + 0.6, y(0) - y(1.25));
    if (head) { ctx.fillStyle = "#f0c8aa"; ctx.fillRect(j * cw, y(1.6), cw + 0.6, y(1.25) - y(1.6)); }
  }
}

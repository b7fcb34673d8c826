// The 2D layout map (SVG, to scale): obstacles, where the guide cannot stand, waypoints, the plan,
// the pose at the playback time; zoom (wheel, buttons), pan (drag empty space), fit, a grid and a
// scale bar in scene units, the cursor's coordinates.
import { fmt } from "./dom.js";
import { drawGrid, insideAny, nice, scaleBar } from "./grid.js";

const NS = "http://www.w3.org/2000/svg";

function el(name, attrs = {}, parent = null) {
  const e = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function ringPath(ring, X, Y) {
  return ring.map((p, i) => `${i ? "L" : "M"}${X(p[0]).toFixed(3)},${Y(p[1]).toFixed(3)}`).join("") + "Z";
}

function segDist(p, a, b) {
  const dx = b[0] - a[0], dy = b[1] - a[1], L = dx * dx + dy * dy;
  let u = L > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / L : 0;
  u = Math.max(0, Math.min(1, u));
  return Math.hypot(p[0] - a[0] - u * dx, p[1] - a[1] - u * dy);
}

export class MapView {
  /** cb: {onChange(waypoints, {final, index}), onSelect(i), onCursor([x, y] | null), onView()} */
  constructor(svg, cb) {
    this.svg = svg; this.cb = cb;
    this.scene = null; this.waypoints = []; this.selected = -1; this.plan = null; this.drag = null;
    this.errors = new Map(); this.forbidden = []; this.readOnly = false;
    svg.addEventListener("pointerdown", (e) => this._down(e));
    svg.addEventListener("pointermove", (e) => this._move(e));
    svg.addEventListener("pointerup", (e) => this._up(e));
    svg.addEventListener("pointercancel", () => { this.drag = null; });
    svg.addEventListener("pointerleave", () => this.cb.onCursor?.(null));
    svg.addEventListener("contextmenu", (e) => this._context(e));
    svg.addEventListener("keydown", (e) => this._key(e));
    svg.addEventListener("wheel", (e) => { if (!this.scene) return; e.preventDefault(); this.zoomAt(Math.exp(-e.deltaY * 0.0015), e.clientX, e.clientY); }, { passive: false });
    new ResizeObserver(() => this._decorate()).observe(svg);
  }

  X = (x) => x - this.scene.bounds[0];
  Y = (y) => this.scene.bounds[3] - y;

  setScene(scene) {
    this.scene = scene; this.plan = null; this.selected = -1; this.errors = new Map(); this.forbidden = [];
    this.svg.replaceChildren();
    const [x0, y0, x1, y1] = scene.bounds, W = x1 - x0, H = y1 - y0;
    el("rect", { class: "bounds", x: 0, y: 0, width: W, height: H }, this.svg);
    this.gGrid = el("g", { id: "grid" }, this.svg);
    this.gForbidden = el("g", { id: "forbidden" }, this.svg);
    const obst = el("g", { id: "obstacles" }, this.svg);
    for (const o of scene.obstacles) {
      const d = [o.polygon, ...(o.holes || [])].map((r) => ringPath(r, this.X, this.Y)).join("");
      const kind = (o.kind || "").toLowerCase() === "unknown" ? "unknown" : o.blocks || "both";
      const p = el("path", { d, class: `obst ${kind}`, "data-id": String(o.id) }, obst);
      el("title", {}, p).textContent = `${o.id}${o.kind ? " (" + o.kind + ")" : ""}: blocks ${o.blocks || "both"}${o.height != null ? ", " + o.height + " high" : ""}`;
    }
    const g = (id) => el("g", { id }, this.svg);
    this.gCone = g("cone-layer"); this.gPlan = g("plan-layer"); this.gLegs = g("legs"); this.gPose = g("pose");
    this.gFail = g("failure"); this.gWps = g("waypoints");
    this.fit();
  }

  // -- view: zoom, pan, fit ---------------------------------------------------------------
  fit() {
    if (!this.scene) return;
    const [x0, y0, x1, y1] = this.knownBox(), W = x1 - x0, H = y1 - y0, pad = Math.max(W, H) * 0.015;
    this.view = { x: this.X(x0) - pad, y: this.Y(y1) - pad, w: W + 2 * pad, h: H + 2 * pad };
    this._applyView();
  }

  /** What fit() shows: the bounds; on a map with unknown cells (a ROS map's unscanned
   *  surroundings), the extent of what is known (the other obstacles) and of the tour. */
  knownBox() {
    const b = this.scene.bounds, obstacles = this.scene.obstacles;
    const unknown = (o) => (o.kind || "").toLowerCase() === "unknown";
    if (!obstacles.some(unknown)) return b;
    const box = [Infinity, Infinity, -Infinity, -Infinity];
    const add = ([x, y]) => { box[0] = Math.min(box[0], x); box[1] = Math.min(box[1], y); box[2] = Math.max(box[2], x); box[3] = Math.max(box[3], y); };
    for (const o of obstacles) if (!unknown(o)) o.polygon.forEach(add);
    (this.scene.tour?.waypoints || []).forEach(add);
    const c = [Math.max(b[0], box[0]), Math.max(b[1], box[1]), Math.min(b[2], box[2]), Math.min(b[3], box[3])];
    return c[2] > c[0] && c[3] > c[1] ? c : b;
  }

  zoomAt(factor, clientX, clientY) {
    if (!this.view) return;
    const [W, H] = [this.scene.bounds[2] - this.scene.bounds[0], this.scene.bounds[3] - this.scene.bounds[1]];
    const maxW = Math.max(W, H) * 3, minW = Math.max(W, H) / 400;
    const w = Math.min(maxW, Math.max(minW, this.view.w / factor));
    const f = this.view.w / w;
    const q = clientX === undefined ? { x: this.view.x + this.view.w / 2, y: this.view.y + this.view.h / 2 } : this._svgPoint(clientX, clientY);
    this.view = { x: q.x - (q.x - this.view.x) / f, y: q.y - (q.y - this.view.y) / f, w, h: this.view.h / f };
    this._applyView();
  }

  panBy(dxPx, dyPx) {
    const m = this.svg.getScreenCTM();
    if (!m) return;
    this.view.x -= dxPx / m.a; this.view.y -= dyPx / m.d;
    this._applyView();
  }

  _applyView() {
    const v = this.view;
    this.svg.setAttribute("viewBox", `${v.x} ${v.y} ${v.w} ${v.h}`);
    this.svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
    this._decorate();
    this._drawWaypoints();
    this._drawFailure();
    this.cb.onView?.();
  }

  /** Marker size: a hundredth of the visible span (markers keep their size on screen). */
  get u() { return this.view ? Math.max(this.view.w, this.view.h) / 100 : 1; }

  pxPerUnit() { return this.svg.getScreenCTM()?.a || 0; }

  _decorate() {
    if (!this.scene || !this.view || !this.gGrid) return;
    const ppu = this.pxPerUnit();
    const step = nice(ppu > 0 ? 60 / ppu : this.view.w / 10);
    const [x0, y0, x1, y1] = this.scene.bounds;
    const vis = [Math.max(x0, this.view.x + x0), Math.max(y0, y1 - this.view.y - this.view.h),
      Math.min(x1, this.view.x + this.view.w + x0), Math.min(y1, y1 - this.view.y)];
    drawGrid(this.gGrid, vis, step, this.X, this.Y);
    this.gridStep = step;
    this.scale = scaleBar(ppu);
    this.cb.onView?.();
  }

  _svgPoint(cx, cy) {
    const pt = this.svg.createSVGPoint(); pt.x = cx; pt.y = cy;
    return pt.matrixTransform(this.svg.getScreenCTM().inverse());
  }

  // -- content ----------------------------------------------------------------------------
  setForbidden(polys) {
    this.forbidden = polys || [];
    if (!this.gForbidden) return;
    this.gForbidden.replaceChildren();
    if (!this.forbidden.length) return;
    const d = this.forbidden.map((rings) => rings.map((r) => ringPath(r, this.X, this.Y)).join("")).join("");
    const p = el("path", { d, class: "forbidden" }, this.gForbidden);
    el("title", {}, p).textContent = "The guide cannot stand here (obstacles grown by the guide radius, the bounds' margin)";
  }

  inForbidden(p) { return insideAny(this.forbidden, p); }

  setWaypoints(wps, selected = this.selected) {
    this.waypoints = wps.map((p) => [p[0], p[1]]);
    this.selected = Math.min(selected, this.waypoints.length - 1);
    this._drawWaypoints();
  }

  /** errors: Map index -> message (highlighted markers, numbered from 1 as shown). */
  setErrors(errors) { this.errors = errors || new Map(); this._drawWaypoints(); }

  _drawWaypoints() {
    if (!this.scene || !this.gLegs) return;
    const { X, Y, u } = this;
    this.gLegs.replaceChildren();
    for (let i = 0; i + 1 < this.waypoints.length; i++) {
      const a = this.waypoints[i], b = this.waypoints[i + 1];
      const attrs = { x1: X(a[0]), y1: Y(a[1]), x2: X(b[0]), y2: Y(b[1]) };
      const hit = el("line", { ...attrs, class: "leghit", "data-leg": i }, this.gLegs);
      el("title", {}, hit).textContent = `Click to insert a waypoint between ${i + 1} and ${i + 2}`;
      el("line", { ...attrs, class: "leg" }, this.gLegs);
    }
    this.gWps.replaceChildren();
    this.waypoints.forEach((p, i) => {
      const bad = this.errors.has(i);
      const g = el("g", { class: "wp" + (i === this.selected ? " selected" : "") + (bad ? " bad" : ""), tabindex: 0, "data-wp": i,
        role: "button", "aria-label": `Waypoint ${i + 1} at ${p[0].toFixed(2)}, ${p[1].toFixed(2)}${bad ? ": " + this.errors.get(i) : ""}` }, this.gWps);
      el("circle", { cx: X(p[0]), cy: Y(p[1]), r: u * (bad ? 2.1 : 1.6) }, g);
      el("text", { x: X(p[0]), y: Y(p[1]), "font-size": u * 1.9 }, g).textContent = String(i + 1);
      if (bad) el("title", {}, g).textContent = `Waypoint ${i + 1}: ${this.errors.get(i)}`;
      g.addEventListener("focus", () => { if (this.selected !== i) this.select(i, false); });
    });
    const n = document.getElementById("wp-count");
    if (n) n.textContent = `(${this.waypoints.length})`;
  }

  select(i, focus = true) {
    this.selected = i;
    for (const g of this.gWps.children) g.classList.toggle("selected", Number(g.dataset.wp) === i);
    if (focus && i >= 0) this.gWps.children[i]?.focus({ preventScroll: true });
    this.cb.onSelect?.(i);
  }

  /** The plan drawn (null: nothing); `stale` draws it faded (its inputs have changed). */
  setPlan(plan, { stale = false } = {}) {
    this.plan = plan;
    if (!this.gPlan) return;
    this.gPlan.replaceChildren();
    this.gPlan.classList.toggle("stale", !!stale);
    if (!plan) { this.gFail.replaceChildren(); this.gPose.replaceChildren(); this.gCone.replaceChildren(); return; }
    const { X, Y } = this, s = plan.samples;
    const pts = (key) => s.map((q) => `${X(q[key].x).toFixed(3)},${Y(q[key].y).toFixed(3)}`).join(" ");
    if (s.length) {
      el("polyline", { class: "path camera", points: pts("camera") }, this.gPlan);
      el("polyline", { class: "path guide", points: pts("target") }, this.gPlan);
    }
    this._drawFailure();
  }

  setStale(stale) { this.gPlan?.classList.toggle("stale", !!stale); }

  _drawFailure() {
    if (!this.gFail) return;
    this.gFail.replaceChildren();
    const plan = this.plan;
    if (!plan || plan.status === "ok" || !plan.failure) return;
    const { X, Y, u } = this, f = plan.failure, s = plan.samples;
    let p = null;
    if (s.length) { const q = s[Math.max(0, Math.min(f.time_index, s.length - 1))].target; p = [q.x, q.y]; }
    else if (plan.waypoints?.length) p = plan.waypoints[0];
    if (!p) return;
    const x = X(p[0]), y = Y(p[1]), r = u * 2.2;
    const g = el("g", { class: "fail" }, this.gFail);
    el("line", { x1: x - r, y1: y - r, x2: x + r, y2: y + r }, g);
    el("line", { x1: x - r, y1: y + r, x2: x + r, y2: y - r }, g);
    const why = Object.entries(f.reasons || {}).filter(([, v]) => v > 0).sort((a, b) => b[1] - a[1]).map(([k, v]) => `${k} ${v}`).join(", ");
    const t = el("text", { x: x + r * 1.3, y: y - r * 0.4, "font-size": u * 2.4 }, g);
    t.textContent = `impossible at t=${fmt(f.t, 2)} s${why ? " (" + why + ")" : ""}`;
    // right of the mark, else left of it, and within the view either way (the width estimated)
    const wide = t.textContent.length * u * 1.25, right = this.view.x + this.view.w;
    const tx = x + r * 1.3 + wide <= right ? x + r * 1.3 : x - r * 1.3 - wide;
    t.setAttribute("x", Math.max(this.view.x, Math.min(tx, right - wide)));
    el("title", {}, g).textContent = f.message;
  }

  /** pose: {guide: [x, y, theta], camera: [x, y, heading]}, width: must-see width */
  setPose(pose, width) {
    if (!this.scene || !this.gPose) return;
    this.gPose.replaceChildren(); this.gCone.replaceChildren();
    if (!pose) return;
    const { X, Y, u } = this, [gx, gy, gth] = pose.guide, [cx, cy, ch] = pose.camera;
    const dx = gx - cx, dy = gy - cy, n = Math.hypot(dx, dy) || 1;
    const nx = (-dy / n) * width / 2, ny = (dx / n) * width / 2;
    el("polygon", { class: "cone", id: "cone", points: `${X(cx)},${Y(cy)} ${X(gx + nx)},${Y(gy + ny)} ${X(gx - nx)},${Y(gy - ny)}` }, this.gCone);
    const r = u * 1.1;
    el("line", { class: "heading", x1: X(gx), y1: Y(gy), x2: X(gx + Math.cos(gth) * r * 2.2), y2: Y(gy + Math.sin(gth) * r * 2.2) }, this.gPose);
    el("circle", { class: "marker guide", id: "guide-marker", cx: X(gx), cy: Y(gy), r }, this.gPose);
    el("line", { class: "heading", x1: X(cx), y1: Y(cy), x2: X(cx + Math.cos(ch) * r * 2.2), y2: Y(cy + Math.sin(ch) * r * 2.2) }, this.gPose);
    el("rect", { class: "marker camera", id: "camera-marker", x: X(cx) - r, y: Y(cy) - r, width: 2 * r, height: 2 * r,
      transform: `rotate(${(-ch * 180) / Math.PI} ${X(cx)} ${Y(cy)})` }, this.gPose);
  }

  /** Scene coordinates of a pointer event. */
  toScene(e) { const q = this._svgPoint(e.clientX, e.clientY); return [q.x + this.scene.bounds[0], this.scene.bounds[3] - q.y]; }

  /** Client (page) coordinates of a scene point (used by tests). */
  toScreen(x, y) {
    const pt = this.svg.createSVGPoint(); pt.x = this.X(x); pt.y = this.Y(y);
    const q = pt.matrixTransform(this.svg.getScreenCTM());
    return [q.x, q.y];
  }

  _inside(p) { const [x0, y0, x1, y1] = this.scene.bounds; return p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1; }

  _round(p) {
    const q = 1 / Math.max(1e-6, 10 ** Math.floor(Math.log10(this.u / 5)));
    return [Math.round(p[0] * q) / q, Math.round(p[1] * q) / q];
  }

  // -- pointer and keys ----------------------------------------------------------------------
  _down(e) {
    if (!this.scene || e.button !== 0) return;
    const wp = e.target.closest?.(".wp");
    if (wp && !this.readOnly) {
      const i = Number(wp.dataset.wp);
      this.select(i);
      this.drag = { i, id: e.pointerId, moved: false, x: e.clientX, y: e.clientY };
      this.svg.setPointerCapture(e.pointerId);
      e.preventDefault();
      return;
    }
    this.drag = { i: -1, id: e.pointerId, moved: false, x: e.clientX, y: e.clientY, lx: e.clientX, ly: e.clientY, leg: e.target.dataset?.leg };
  }

  _move(e) {
    if (this.scene) this.cb.onCursor?.(this.toScene(e));
    const d = this.drag;
    if (!d || e.pointerId !== d.id) return;
    if (!d.moved && Math.hypot(e.clientX - d.x, e.clientY - d.y) < 4) return;
    if (!d.moved && d.i < 0) this.svg.setPointerCapture?.(e.pointerId);
    d.moved = true;
    if (d.i < 0) { // pan by dragging empty space
      this.svg.classList.add("panning");
      this.panBy(e.clientX - d.lx, e.clientY - d.ly);
      d.lx = e.clientX; d.ly = e.clientY;
      return;
    }
    const p = this._round(this.toScene(e));
    if (!this._inside(p)) return;
    this.waypoints[d.i] = p;
    this._drawWaypoints();
    this.cb.onChange(this.waypoints, { final: false, index: d.i });
  }

  _up(e) {
    const d = this.drag;
    this.drag = null;
    this.svg.classList.remove("panning");
    if (!d || e.pointerId !== d.id || !this.scene) return;
    this.svg.releasePointerCapture?.(e.pointerId);
    if (d.i >= 0) {
      if (d.moved) this.cb.onChange(this.waypoints, { final: true, index: d.i });
      this.gWps.children[d.i]?.focus({ preventScroll: true });
      return;
    }
    if (d.moved || this.readOnly) return;
    const p = this._round(this.toScene(e));
    if (!this._inside(p)) return;
    let at = this.waypoints.length;
    if (d.leg !== undefined) at = Number(d.leg) + 1;
    else if (e.shiftKey && this.waypoints.length >= 2) at = this._bestInsert(p);
    this.waypoints.splice(at, 0, p);
    this.selected = at;
    this._drawWaypoints();
    this.svg.focus({ preventScroll: true });
    this.cb.onChange(this.waypoints, { final: true, index: at });
  }

  _bestInsert(p) {
    let best = 1, bd = Infinity;
    for (let i = 0; i + 1 < this.waypoints.length; i++) {
      const dd = segDist(p, this.waypoints[i], this.waypoints[i + 1]);
      if (dd < bd) { bd = dd; best = i + 1; }
    }
    return best;
  }

  _context(e) {
    const wp = e.target.closest?.(".wp");
    if (!wp || this.readOnly) return;
    e.preventDefault();
    this.remove(Number(wp.dataset.wp));
  }

  remove(i) {
    if (i < 0 || i >= this.waypoints.length) return;
    this.waypoints.splice(i, 1);
    this.selected = Math.min(i, this.waypoints.length - 1);
    this._drawWaypoints();
    if (this.selected >= 0) this.gWps.children[this.selected]?.focus({ preventScroll: true });
    else this.svg.focus({ preventScroll: true });
    this.cb.onChange(this.waypoints, { final: true, index: -1 });
  }

  _key(e) {
    if (e.ctrlKey || e.metaKey) return;
    if (e.key === "+" || e.key === "=") { e.preventDefault(); this.zoomAt(1.25); return; }
    if (e.key === "-") { e.preventDefault(); this.zoomAt(0.8); return; }
    if (e.key === "0") { e.preventDefault(); this.fit(); return; }
    const i = this.selected;
    if (this.readOnly) return;
    if ((e.key === "Delete" || e.key === "Backspace") && i >= 0) { e.preventDefault(); this.remove(i); return; }
    const step = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] }[e.key];
    if (step && i >= 0) {
      e.preventDefault();
      const k = this.u * (e.shiftKey ? 5 : 1);
      const p = this._round([this.waypoints[i][0] + step[0] * k, this.waypoints[i][1] + step[1] * k]);
      if (!this._inside(p)) return;
      this.waypoints[i] = p;
      this._drawWaypoints();
      this.gWps.children[i]?.focus({ preventScroll: true });
      this.cb.onChange(this.waypoints, { final: true, index: i, coalesce: `nudge-${i}` });
    } else if (e.key === "Escape") {
      this.select(-1, false);
    }
  }
}

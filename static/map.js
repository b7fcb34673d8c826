// The 2D layout map (SVG, to scale): obstacles, waypoints, the plan, the pose at the playback time.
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
  const dx = b[0] - a[0], dy = b[1] - a[1];
  const L = dx * dx + dy * dy;
  let u = L > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / L : 0;
  u = Math.max(0, Math.min(1, u));
  return Math.hypot(p[0] - a[0] - u * dx, p[1] - a[1] - u * dy);
}

export class MapView {
  /** cb: {onChange(waypoints, {final}), onSelect(i)} */
  constructor(svg, cb) {
    this.svg = svg;
    this.cb = cb;
    this.scene = null;
    this.waypoints = [];
    this.selected = -1;
    this.plan = null;
    this.drag = null;
    svg.addEventListener("pointerdown", (e) => this._down(e));
    svg.addEventListener("pointermove", (e) => this._move(e));
    svg.addEventListener("pointerup", (e) => this._up(e));
    svg.addEventListener("pointercancel", () => { this.drag = null; });
    svg.addEventListener("contextmenu", (e) => this._context(e));
    svg.addEventListener("keydown", (e) => this._key(e));
  }

  X = (x) => x - this.scene.bounds[0];
  Y = (y) => this.scene.bounds[3] - y;

  setScene(scene) {
    this.scene = scene;
    this.plan = null;
    this.selected = -1;
    const [x0, y0, x1, y1] = scene.bounds;
    const W = x1 - x0, H = y1 - y0;
    this.u = Math.max(W, H) / 100; // a "map unit" for marker sizes
    const pad = this.u * 1.5;
    this.svg.setAttribute("viewBox", `${-pad} ${-pad} ${W + 2 * pad} ${H + 2 * pad}`);
    this.svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
    this.svg.replaceChildren();
    el("rect", { class: "bounds", x: 0, y: 0, width: W, height: H }, this.svg);
    const obst = el("g", { id: "obstacles" }, this.svg);
    for (const o of scene.obstacles) {
      const d = [o.polygon, ...(o.holes || [])].map((r) => ringPath(r, this.X, this.Y)).join("");
      const p = el("path", { d, class: `obst ${o.blocks || "both"}`, "data-id": o.id }, obst);
      const t = el("title", {}, p);
      t.textContent = `${o.id}${o.kind ? " (" + o.kind + ")" : ""}: blocks ${o.blocks || "both"}${o.height != null ? ", " + o.height + " high" : ""}`;
    }
    this.gCone = el("g", { id: "cone-layer" }, this.svg);
    this.gPlan = el("g", { id: "plan-layer" }, this.svg);
    this.gLegs = el("g", { id: "legs" }, this.svg);
    this.gPose = el("g", { id: "pose" }, this.svg);
    this.gFail = el("g", { id: "failure" }, this.svg);
    this.gWps = el("g", { id: "waypoints" }, this.svg);
  }

  setWaypoints(wps, selected = this.selected) {
    this.waypoints = wps.map((p) => [p[0], p[1]]);
    this.selected = Math.min(selected, this.waypoints.length - 1);
    this._drawWaypoints();
  }

  _drawWaypoints() {
    if (!this.scene) return;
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
      const g = el("g", { class: "wp" + (i === this.selected ? " selected" : ""), tabindex: 0, "data-wp": i,
        role: "button", "aria-label": `Waypoint ${i + 1} at ${p[0].toFixed(1)}, ${p[1].toFixed(1)}` }, this.gWps);
      el("circle", { cx: X(p[0]), cy: Y(p[1]), r: u * 1.6 }, g);
      const t = el("text", { x: X(p[0]), y: Y(p[1]), "font-size": u * 1.9 }, g);
      t.textContent = String(i + 1);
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

  setPlan(plan) {
    this.plan = plan;
    this.gPlan.replaceChildren();
    this.gFail.replaceChildren();
    if (!plan || !this.scene) return;
    const { X, Y, u } = this;
    const s = plan.samples;
    const pts = (key) => s.map((q) => `${X(q[key].x).toFixed(2)},${Y(q[key].y).toFixed(2)}`).join(" ");
    if (s.length) {
      el("polyline", { class: "path camera", points: pts("camera") }, this.gPlan);
      el("polyline", { class: "path guide", points: pts("target") }, this.gPlan);
    }
    if (plan.status !== "ok" && plan.failure) {
      const f = plan.failure;
      let p = null;
      if (s.length) { const q = s[Math.max(0, Math.min(f.time_index, s.length - 1))].target; p = [q.x, q.y]; }
      else if (plan.waypoints?.length) p = plan.waypoints[0];
      if (p) {
        const x = X(p[0]), y = Y(p[1]), r = u * 2.2;
        const g = el("g", { class: "fail" }, this.gFail);
        el("line", { x1: x - r, y1: y - r, x2: x + r, y2: y + r }, g);
        el("line", { x1: x - r, y1: y + r, x2: x + r, y2: y - r }, g);
        const why = Object.entries(f.reasons || {}).filter(([, v]) => v > 0).sort((a, b) => b[1] - a[1])
          .map(([k, v]) => `${k} ${v}`).join(", ");
        const t = el("text", { x: x + r * 1.3, y: y - r * 0.4, "font-size": u * 2.4 }, g);
        t.textContent = `impossible at t=${f.t}s${why ? " (" + why + ")" : ""}`;
        const [x0, , x1] = this.scene.bounds;
        if (x + r * 1.3 + t.textContent.length * u * 1.25 > x1 - x0) {
          t.setAttribute("text-anchor", "end");
          t.setAttribute("x", x - r * 1.3);
        }
        el("title", {}, g).textContent = f.message;
      }
    }
  }

  /** pose: {guide: [x, y, theta], camera: [x, y, heading]}, width: must-see width */
  setPose(pose, width) {
    if (!this.scene) return;
    this.gPose.replaceChildren();
    this.gCone.replaceChildren();
    if (!pose) return;
    const { X, Y, u } = this;
    const [gx, gy, gth] = pose.guide, [cx, cy, ch] = pose.camera;
    let dx = gx - cx, dy = gy - cy;
    const n = Math.hypot(dx, dy) || 1;
    const nx = (-dy / n) * width / 2, ny = (dx / n) * width / 2;
    el("polygon", { class: "cone", id: "cone",
      points: `${X(cx)},${Y(cy)} ${X(gx + nx)},${Y(gy + ny)} ${X(gx - nx)},${Y(gy - ny)}` }, this.gCone);
    const r = u * 1.1;
    el("line", { class: "heading", x1: X(gx), y1: Y(gy), x2: X(gx + Math.cos(gth) * r * 2.2), y2: Y(gy + Math.sin(gth) * r * 2.2) }, this.gPose);
    el("circle", { class: "marker guide", id: "guide-marker", cx: X(gx), cy: Y(gy), r }, this.gPose);
    el("line", { class: "heading", x1: X(cx), y1: Y(cy), x2: X(cx + Math.cos(ch) * r * 2.2), y2: Y(cy + Math.sin(ch) * r * 2.2) }, this.gPose);
    el("rect", { class: "marker camera", id: "camera-marker", x: X(cx) - r, y: Y(cy) - r, width: 2 * r, height: 2 * r,
      transform: `rotate(${(-ch * 180) / Math.PI} ${X(cx)} ${Y(cy)})` }, this.gPose);
  }

  /** Scene coordinates of a pointer event. */
  toScene(e) {
    const pt = this.svg.createSVGPoint();
    pt.x = e.clientX; pt.y = e.clientY;
    const q = pt.matrixTransform(this.svg.getScreenCTM().inverse());
    return [q.x + this.scene.bounds[0], this.scene.bounds[3] - q.y];
  }

  /** Client (page) coordinates of a scene point (used by tests). */
  toScreen(x, y) {
    const pt = this.svg.createSVGPoint();
    pt.x = this.X(x); pt.y = this.Y(y);
    const q = pt.matrixTransform(this.svg.getScreenCTM());
    return [q.x, q.y];
  }

  _inside(p) {
    const [x0, y0, x1, y1] = this.scene.bounds;
    return p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1;
  }

  _round(p) {
    const q = this.u < 0.5 ? 100 : 10;
    return [Math.round(p[0] * q) / q, Math.round(p[1] * q) / q];
  }

  _down(e) {
    if (!this.scene || e.button !== 0) return;
    const wp = e.target.closest?.(".wp");
    if (wp) {
      const i = Number(wp.dataset.wp);
      this.select(i);
      this.drag = { i, id: e.pointerId, moved: false, x: e.clientX, y: e.clientY };
      this.svg.setPointerCapture(e.pointerId);
      e.preventDefault();
      return;
    }
    this.drag = { i: -1, id: e.pointerId, moved: false, x: e.clientX, y: e.clientY, leg: e.target.dataset?.leg };
  }

  _move(e) {
    const d = this.drag;
    if (!d || d.i < 0 || e.pointerId !== d.id) return;
    if (!d.moved && Math.hypot(e.clientX - d.x, e.clientY - d.y) < 3) return;
    d.moved = true;
    const p = this._round(this.toScene(e));
    if (!this._inside(p)) return;
    this.waypoints[d.i] = p;
    this._drawWaypoints();
    this.cb.onChange(this.waypoints, { final: false });
  }

  _up(e) {
    const d = this.drag;
    this.drag = null;
    if (!d || e.pointerId !== d.id || !this.scene) return;
    if (d.i >= 0) {
      this.svg.releasePointerCapture?.(e.pointerId);
      if (d.moved) this.cb.onChange(this.waypoints, { final: true });
      this.gWps.children[d.i]?.focus({ preventScroll: true });
      return;
    }
    if (Math.hypot(e.clientX - d.x, e.clientY - d.y) > 4) return;
    const p = this._round(this.toScene(e));
    if (!this._inside(p)) return;
    let at = this.waypoints.length;
    if (d.leg !== undefined) at = Number(d.leg) + 1;
    else if (e.shiftKey && this.waypoints.length >= 2) at = this._bestInsert(p);
    this.waypoints.splice(at, 0, p);
    this.selected = at;
    this._drawWaypoints();
    this.svg.focus({ preventScroll: true });
    this.cb.onChange(this.waypoints, { final: true });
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
    if (!wp) return;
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
    this.cb.onChange(this.waypoints, { final: true });
  }

  _key(e) {
    const i = this.selected;
    if ((e.key === "Delete" || e.key === "Backspace") && i >= 0) {
      e.preventDefault();
      this.remove(i);
      return;
    }
    const step = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] }[e.key];
    if (step && i >= 0) {
      e.preventDefault();
      const k = this.u * (e.shiftKey ? 5 : 1);
      const p = this._round([this.waypoints[i][0] + step[0] * k, this.waypoints[i][1] + step[1] * k]);
      if (!this._inside(p)) return;
      this.waypoints[i] = p;
      this._drawWaypoints();
      this.gWps.children[i]?.focus({ preventScroll: true });
      this.cb.onChange(this.waypoints, { final: true });
    } else if (e.key === "Escape") {
      this.select(-1, false);
    }
  }
}

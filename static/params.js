// The planning controls, built from the scene's parameter specs (GET /api/scenes/{id}/defaults):
// every parameter with its unit, range and step; parameters added to the library later appear
// by themselves. Values are kept exactly as given (a slider snaps, the value does not).
import { h, num } from "./dom.js";

const LABELS = {
  guide_speed: "Guide speed", guide_radius: "Guide radius", camera_radius: "Camera radius", v_max: "Camera speed",
  must_see_width: "Must-see width", fov_half_angle_deg: "View cone ±", l_min: "Distance min", l0: "Distance",
  l_max: "Distance max", phi0_deg: "Direction", phi_range_deg: "Direction range", dphi_deg: "Direction step",
  dp: "Distance step", grid: "Guide grid", waypoint_tolerance: "Waypoint tol.", max_turn_rate_deg: "Turn rate",
  guide_heading_deg: "Fixed heading", guide_accel: "Guide accel.", queue: "BFP queue", smoothing: "Smoothing", legality: "Legality",
  max_steps: "Max steps", dt: "Time step", time: "Time", direction: "Direction", distance: "Distance",
  movement: "Movement",
};
const GROUPS = [["camera", "Camera"], ["view", "View"], ["guide", "Guide"], ["search", "Search"]];
const ORDERED = ["l_min", "l0", "l_max"];
// sent only when changed from the scene's default: the service caps max_steps, and fits l_min
// and phi_range_deg to a tour their defaults cannot follow (the plan's `fitted`)
const SEND_IF_CHANGED = new Set(["max_steps", "l_min", "phi_range_deg"]);

const label = (k) => LABELS[k] || k.replace(/_deg$/, "").replace(/_/g, " ").replace(/^./, (c) => c.toUpperCase());

/** The planner a request without one gets (the service's default). */
export const DEFAULT_PLANNER = "optimal";

/** Whether the time weight changes anything, and why not. */
export function timeWeightRule(planner, queue) {
  if (planner === "optimal") return { active: false, why: "inactive: the optimal planner minimises the cost without it" };
  if (planner === "beam") return { active: false, why: "inactive: the beam planner minimises the cost without it (f1 is the same for every complete path)" };
  if (queue !== "single") return { active: false, why: "inactive with BFP queue two_level (it orders by depth first); set Search › BFP queue to single" };
  return { active: true, why: "trades depth against the viewing terms (BFP, queue single)" };
}

export class ParamPanel {
  /** containers: {camera, view, guide, search, weights} elements; onChange(key, {final}) */
  constructor(root, weightsRoot, onChange) {
    this.root = root; this.weightsRoot = weightsRoot; this.onChange = onChange;
    this.specs = []; this.defaults = {}; this.values = {}; this.rows = {}; this.planner = DEFAULT_PLANNER;
    this.disabled = false;
  }

  build(doc) {
    this.specs = doc.specs;
    this.units = doc.units;
    this.defaults = {};
    for (const s of doc.specs) this.defaults[s.name] = s.group === "weights" ? doc.weights?.[s.name] ?? s.default : s.default;
    this.values = structuredClone(this.defaults);
    this.rows = {};
    this.root.replaceChildren();
    this.weightsRoot.replaceChildren();
    for (const [g, title] of GROUPS) {
      const specs = doc.specs.filter((s) => s.group === g);
      if (!specs.length) continue;
      const body = h("div", { class: "sliders" });
      for (const s of specs) this._row(body, s);
      const sec = g === "search" ? h("details", { class: "group" }, h("summary", {}, title), body)
        : h("section", { class: "group" }, h("h3", {}, title), body);
      this.root.append(sec);
    }
    const w = h("div", { class: "sliders" });
    for (const s of doc.specs.filter((s) => s.group === "weights")) this._row(w, s);
    this.timeNote = h("p", { class: "help", id: "time-note" });
    this.weightsRoot.append(w, this.timeNote);
    this._refreshTime();
  }

  _row(body, s) {
    const id = `s-${s.name}`;
    const unit = s.unit ? h("span", { class: "unit" }, s.unit) : h("span", { class: "unit" });
    const lab = h("label", { for: id, title: s.description }, label(s.name));
    let ctl;
    if (s.kind === "choice") {
      ctl = h("select", { id, title: s.description, class: "wide" }, s.choices.map((c) => h("option", { value: c }, c)));
      ctl.addEventListener("change", () => this._set(s.name, ctl.value, true));
    } else if (s.kind === "bool") {
      ctl = h("input", { type: "checkbox", id, title: s.description });
      ctl.addEventListener("change", () => this._set(s.name, ctl.checked, true));
    } else if (s.kind === "pair") {
      const a = h("input", { type: "number", id, min: 2, max: 4096, step: 1, class: "pair", "aria-label": `${label(s.name)} columns` });
      const b = h("input", { type: "number", id: `${id}-b`, min: 2, max: 4096, step: 1, class: "pair", "aria-label": `${label(s.name)} rows` });
      const read = () => this._set(s.name, [Math.round(Number(a.value)), Math.round(Number(b.value))], true);
      a.addEventListener("change", read); b.addEventListener("change", read);
      ctl = h("span", { class: "wide pairs" }, a, "×", b);
    } else {
      ctl = this._numeric(s, id);
    }
    const row = { spec: s, ctl, lab };
    this.rows[s.name] = row;
    body.append(lab, ctl, unit);
    this._show(s.name);
  }

  _numeric(s, id) {
    const wrap = h("span", { class: "numeric" });
    const optional = s.kind === "optional_number";
    const auto = optional ? h("input", { type: "checkbox", id: `a-${s.name}`, title: "automatic (derived)", "aria-label": `${label(s.name)} automatic` }) : null;
    const range = s.kind === "integer" ? null : h("input", { type: "range", id, min: s.minimum, max: s.maximum, step: s.step ?? "any", title: s.description });
    const box = h("input", { type: "number", id: range ? `n-${s.name}` : id, step: "any", min: s.minimum ?? undefined,
      title: s.description, "aria-label": `${label(s.name)}${s.unit ? " (" + s.unit + ")" : ""}`, class: "box",
      placeholder: optional ? "auto" : undefined });
    if (range) {
      range.dataset.key = s.name;
      range.addEventListener("input", () => { this._set(s.name, Number(range.value), false); });
      range.addEventListener("change", () => { this._set(s.name, Number(range.value), true); });
    }
    box.addEventListener("input", () => { if (box.value !== "" && Number.isFinite(Number(box.value))) this._set(s.name, Number(box.value), false, box); });
    box.addEventListener("change", () => { if (box.value !== "" && Number.isFinite(Number(box.value))) this._set(s.name, Number(box.value), true, box); else this._show(s.name); });
    if (auto) {
      auto.addEventListener("change", () => this._set(s.name, auto.checked ? null : (this.defaults[s.name] ?? s.minimum ?? 0), true));
      wrap.append(h("label", { class: "auto", title: "automatic (derived): the box then says auto" }, auto));
    }
    if (range) wrap.append(range);
    wrap.append(box);
    return wrap;
  }

  _set(key, value, final, source = null) {
    if (this.disabled) return;
    this.values[key] = value;
    if (ORDERED.includes(key) && typeof value === "number") this._order(key, value);
    for (const k of ORDERED.includes(key) ? ORDERED : [key]) this._show(k, k === key ? source : null);
    if (key === "queue") this._refreshTime();
    this.onChange?.(key, { final });
  }

  _order(key, v) {
    const V = this.values, step = this.rows.l_max?.spec.step || 0.01;
    if (key === "l_min") { if (V.l0 < v) V.l0 = v; if (V.l_max <= v) V.l_max = v + step; }
    if (key === "l0") { if (V.l_min > v) V.l_min = v; if (V.l_max < v) V.l_max = v; }
    if (key === "l_max") { if (V.l0 > v) V.l0 = v; if (V.l_min >= v) V.l_min = Math.max(0, v - step); }
  }

  /** Put a value into its controls (a slider's range grows to hold it: nothing is clamped). */
  _show(key, source = null) {
    const row = this.rows[key];
    if (!row) return;
    const v = this.values[key], s = row.spec;
    if (s.kind === "choice") { row.ctl.value = v; return; }
    if (s.kind === "bool") { row.ctl.checked = !!v; return; }
    if (s.kind === "pair") { const [a, b] = row.ctl.querySelectorAll("input"); a.value = v?.[0] ?? ""; b.value = v?.[1] ?? ""; return; }
    const range = row.ctl.querySelector("input[type=range]"), box = row.ctl.querySelector("input[type=number]");
    const auto = row.ctl.querySelector(".auto input");
    if (auto) auto.checked = v === null || v === undefined;
    const isNull = v === null || v === undefined;
    if (range) {
      range.disabled = isNull || this.disabled || (key === "time" && !this.timeActive);
      if (!isNull) {
        if (v > Number(range.max)) range.max = String(v);
        if (v < Number(range.min)) range.min = String(v);
        range.value = String(v);
      }
    }
    box.disabled = isNull || this.disabled;
    if (box !== source) box.value = isNull ? "" : num(v);
  }

  setPlanner(planner) { this.planner = planner; this._refreshTime(); }

  _refreshTime() {
    const rule = timeWeightRule(this.planner, this.values.queue ?? "two_level");
    this.timeActive = rule.active;
    if (this.timeNote) {
      this.timeNote.textContent = `Time weight ${rule.why}.`;
      this.timeNote.classList.toggle("inactive", !rule.active);
    }
    const row = this.rows.time;
    if (row) { row.lab.classList.toggle("inactive", !rule.active); row.lab.title = `Time weight ${rule.why}`; this._show("time"); }
  }

  setDisabled(on) { this.disabled = on; for (const k of Object.keys(this.rows)) this._show(k); for (const el of this.root.querySelectorAll("select, input[type=checkbox]")) el.disabled = on; }

  /** {params, weights} to send: every value (nulls left out: derived), max_steps only when changed. */
  request() {
    const params = {}, weights = {};
    for (const s of this.specs) {
      const v = this.values[s.name];
      if (v === null || v === undefined) continue;
      if (s.group === "weights") { weights[s.name] = v; continue; }
      if (SEND_IF_CHANGED.has(s.name) && JSON.stringify(v) === JSON.stringify(this.defaults[s.name])) continue;
      params[s.name] = v;
    }
    return { params, weights };
  }

  snapshot() { return structuredClone(this.values); }

  /** Adopt values (a tour, a plan, an undo step); unknown keys are ignored, missing ones keep theirs. */
  apply(values, { fromDefaults = false } = {}) {
    const base = fromDefaults ? structuredClone(this.defaults) : this.values;
    for (const [k, v] of Object.entries(values || {})) if (k in this.defaults) base[k] = v;
    this.values = base;
    for (const k of Object.keys(this.rows)) this._show(k);
    this._refreshTime();
  }

  reset() { this.values = structuredClone(this.defaults); for (const k of Object.keys(this.rows)) this._show(k); this._refreshTime(); }
}

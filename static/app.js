// camtrack page: pick a scene, place waypoints, tune, plan on every change, watch in 3D.
import { MapView } from "./map.js";

const $ = (id) => document.getElementById(id);
const CLIENT_ID = (crypto.randomUUID?.() || String(Math.random()).slice(2)).slice(0, 36);
const DEBOUNCE_MS = 30;
const PARAM_DEFAULTS = { l_min: 12, l0: 20, l_max: 60, phi_range_deg: 220, fov_half_angle_deg: 15, v_max: 6.3, must_see_width: 2.0 };
const WEIGHTS = [
  ["time", "Time", 0, 2000, 10, 1000, "Weight of time-to-go: higher dives faster to the tour's end"],
  ["direction", "Direction", 0, 1000, 5, 0, "Stay right behind the guide"],
  ["distance", "Distance", 0, 1000, 5, 100, "Stay near the preferred distance l0"],
  ["movement", "Movement", 0, 1000, 5, 0, "Move the camera as little as possible"],
];

const S = {
  scenes: [], sceneId: null, scene: null,
  plan: null, planId: null, planSeq: 0, inflight: null, timer: null, pending: false,
  ownIds: new Set(),
  playback: { t: 0, playing: false, speed: 4, at: performance.now() },
  scrubbing: false, lastScrubPost: 0,
  viewerPort: null,
  // measurements (read by tests and the benchmark)
  marks: { changeAt: 0, drawn: [], viewerShown: {}, errors: [] },
};
window.__camtrack = S;

// ---------------------------------------------------------------- status line
function status(text, kind = "") {
  const s = $("status");
  s.textContent = text;
  s.title = text;
  s.className = "status " + kind;
}

function fmt(v, d = 1) { return Number(v).toFixed(d); }

function planSummary(plan, roundTripMs) {
  const st = plan.stats || {};
  const units = S.scene?.units || "m";
  const n = plan.samples.length;
  const head = `${plan.status === "ok" ? "✓ ok" : "✗ " + plan.status} · planned in ${fmt(st.planning_ms ?? 0, 0)} ms` +
    ` · cost ${fmt(st.cost ?? 0)} · camera path ${fmt(st.camera_path_length ?? 0)} ${units} · ${n} samples`;
  const rt = roundTripMs != null ? ` · ${fmt(roundTripMs, 0)} ms round trip` : "";
  if (plan.status !== "ok" && plan.failure) return { text: `${head} — ${plan.failure.message}`, kind: "bad" };
  return { text: head + rt, kind: "" };
}

// ---------------------------------------------------------------- controls
function sliderRow(container, key, label, min, max, step, value, hint, onInput) {
  const id = `s-${key}`;
  const lab = document.createElement("label");
  lab.htmlFor = id; lab.textContent = label; lab.title = hint;
  const inp = document.createElement("input");
  Object.assign(inp, { type: "range", id, min, max, step, value });
  inp.dataset.key = key; inp.title = hint;
  const out = document.createElement("output");
  out.htmlFor = id; out.id = `${id}-out`;
  out.textContent = Number(value).toString();
  inp.addEventListener("input", () => { out.textContent = Number(inp.value).toString(); onInput(key, inp); });
  container.append(lab, inp, out);
  return inp;
}

function buildWeightSliders() {
  const c = $("weights");
  c.replaceChildren();
  for (const [k, label, min, max, step, v, hint] of WEIGHTS) sliderRow(c, k, label, min, max, step, v, hint, () => changed());
}

function setSlider(key, value) {
  const inp = $(`s-${key}`);
  if (!inp) return;
  inp.value = value;
  $(`s-${key}-out`).textContent = Number(inp.value).toString();
}

function paramSpec(defaults) {
  const lTop = Math.max(10, Math.ceil(defaults.l_max * 1.6));
  const lStep = lTop > 40 ? 1 : 0.5;
  const vTop = Math.max(1, Math.ceil(defaults.v_max * 3));
  const wTop = Math.max(1, Math.ceil(defaults.must_see_width * 4));
  return [
    ["l_min", "l min", 0, lTop, lStep, "Closest the camera may come"],
    ["l0", "l0", 0, lTop, lStep, "Preferred view distance"],
    ["l_max", "l max", lStep, lTop, lStep, "Farthest the camera may go"],
    ["phi_range_deg", "φ range°", 0, 360, 5, "Allowed tracking directions around 'right behind' (degrees, full range)"],
    ["fov_half_angle_deg", "view cone ±°", 1, 60, 1, "Half-angle of the camera's view cone (degrees)"],
    ["v_max", "v max", 0.1, vTop, 0.1, "Camera's maximal speed"],
    ["must_see_width", "must-see w", 0.1, wTop, 0.1, "Width around the guide that must stay visible"],
  ];
}

function buildParamSliders(defaults) {
  const c = $("params");
  c.replaceChildren();
  for (const [k, label, min, max, step, hint] of paramSpec(defaults)) {
    sliderRow(c, k, label, min, max, step, defaults[k], hint, (key, inp) => {
      keepDistancesOrdered(key, Number(inp.value));
      changed();
    });
  }
}

function keepDistancesOrdered(key, v) {
  const get = (k) => Number($(`s-${k}`).value);
  if (key === "l_min") { if (get("l0") < v) setSlider("l0", v); if (get("l_max") <= v) setSlider("l_max", v + Number($("s-l_max").step)); }
  if (key === "l0") { if (get("l_min") > v) setSlider("l_min", v); if (get("l_max") < v) setSlider("l_max", v); }
  if (key === "l_max") { if (get("l0") > v) setSlider("l0", v); if (get("l_min") >= v) setSlider("l_min", Math.max(0, v - Number($("s-l_max").step))); }
}

function readWeights() { return Object.fromEntries(WEIGHTS.map(([k]) => [k, Number($(`s-${k}`).value)])); }
function readParams() { return Object.fromEntries(Object.keys(PARAM_DEFAULTS).map((k) => [k, Number($(`s-${k}`).value)])); }
function readPlanner() { return document.querySelector("input[name=planner]:checked").value; }

function sceneDefaults(scene) {
  return { ...PARAM_DEFAULTS, ...Object.fromEntries(Object.entries(scene.tour?.params || {}).filter(([k]) => k in PARAM_DEFAULTS)) };
}

// ---------------------------------------------------------------- the map
const map = new MapView($("map"), {
  onChange: () => changed(),
});
window.__camtrack_map = map;

// ---------------------------------------------------------------- API helpers
async function api(path, opts = {}) {
  const r = await fetch(path, opts);
  let body = null;
  const ct = r.headers.get("content-type") || "";
  if (ct.includes("json")) body = await r.json();
  else body = await r.text();
  return { ok: r.ok, status: r.status, body, headers: r.headers };
}

function errorText(body) {
  if (!body) return "request failed";
  const d = body.detail ?? body;
  if (Array.isArray(d)) return d.map((x) => `${(x.loc || []).filter((p) => p !== "body").join(".") || "request"}: ${x.msg}`).join("; ");
  if (typeof d === "object") return d.message || d.error || JSON.stringify(d);
  return String(d);
}

// ---------------------------------------------------------------- scenes
async function loadScenes(selectId) {
  const r = await api("/api/scenes");
  S.scenes = r.body.items;
  const sel = $("scene");
  sel.replaceChildren();
  const groups = { bundled: document.createElement("optgroup"), uploaded: document.createElement("optgroup") };
  groups.bundled.label = "Bundled"; groups.uploaded.label = "Uploaded";
  for (const s of S.scenes) {
    const o = document.createElement("option");
    o.value = s.id; o.textContent = `${s.name} (${s.id})`;
    (s.bundled ? groups.bundled : groups.uploaded).appendChild(o);
  }
  sel.appendChild(groups.bundled);
  if (groups.uploaded.children.length) sel.appendChild(groups.uploaded);
  if (selectId) sel.value = selectId;
}

async function selectScene(id, { plan = true, waypoints = null } = {}) {
  const r = await api(`/api/scenes/${encodeURIComponent(id)}`);
  if (!r.ok) { status(`Cannot load scene ${id}: ${errorText(r.body)}`, "bad"); return false; }
  S.sceneId = id;
  S.scene = r.body;
  $("scene").value = id;
  S.plan = null; S.planId = null;
  map.setScene(S.scene);
  buildParamSliders(sceneDefaults(S.scene));
  map.setWaypoints(waypoints || S.scene.tour?.waypoints || []);
  updateExport();
  if (plan) changed(true);
  return true;
}

// ---------------------------------------------------------------- planning (debounced; newest wins)
function changed(immediate = false) {
  S.marks.changeAt = performance.now();
  S.pending = true;
  clearTimeout(S.timer);
  S.timer = setTimeout(runPlan, immediate ? 0 : DEBOUNCE_MS);
}

async function runPlan() {
  S.timer = null;
  if (!S.scene) return;
  const wps = map.waypoints;
  if (wps.length < 2) {
    S.pending = false;
    status("Click the map to add waypoints: a tour needs at least 2.", "warn");
    return;
  }
  if (S.inflight) S.inflight.abort();
  const ctl = new AbortController();
  S.inflight = ctl;
  const seq = ++S.planSeq;
  const changeAt = S.marks.changeAt;
  const body = { scene_id: S.sceneId, waypoints: wps, weights: readWeights(), params: readParams(), planner: readPlanner() };
  status("Planning…", "busy");
  const t0 = performance.now();
  let r;
  try {
    r = await api("/api/plans", {
      method: "POST", signal: ctl.signal,
      headers: { "content-type": "application/json", "x-camtrack-client": CLIENT_ID },
      body: JSON.stringify(body),
    });
  } catch (e) {
    if (e.name === "AbortError") return; // superseded by a newer request
    if (seq === S.planSeq) { S.pending = false; status(`Network error: ${e.message}`, "bad"); }
    return;
  }
  if (seq !== S.planSeq) return;
  S.inflight = null;
  if (r.status === 503) { // every worker busy: try again shortly, unless something newer comes
    setTimeout(() => { if (seq === S.planSeq && !S.timer) runPlan(); }, 250);
    return;
  }
  S.pending = false;
  if (!r.ok) {
    status(`Cannot plan: ${errorText(r.body)}`, "bad");
    return;
  }
  const plan = r.body;
  S.ownIds.add(plan.id);
  showPlan(plan, { roundTripMs: performance.now() - t0, changeAt });
  api("/api/viewer/show", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify({ plan_id: plan.id }) })
    .catch(() => {});
}

function showPlan(plan, { roundTripMs = null, changeAt = null } = {}) {
  S.plan = plan;
  S.planId = plan.id;
  map.setPlan(plan);
  const n = plan.samples.length;
  const tEnd = n ? plan.samples[n - 1].t : 0;
  const time = $("time");
  time.min = n ? plan.samples[0].t : 0;
  time.max = Math.max(tEnd, 0.1);
  time.step = Math.min(0.1, plan.params?.dt || 0.1);
  S.playback.t = Math.min(currentTime(), tEnd);
  S.playback.at = performance.now();
  const { text, kind } = planSummary(plan, roundTripMs);
  status(text, kind);
  updateExport();
  drawPose();
  const drawnAt = performance.now();
  S.marks.drawn.push({ id: plan.id, at: drawnAt, latency: changeAt ? drawnAt - changeAt : null });
  if (S.marks.drawn.length > 200) S.marks.drawn.shift();
}

function updateExport() {
  const a = $("export");
  if (S.planId) {
    a.href = `/api/plans/${S.planId}/tour.html`;
    a.classList.remove("disabled");
    a.removeAttribute("aria-disabled");
    a.setAttribute("download", `tour-${S.planId}.html`);
  } else {
    a.href = "#";
    a.classList.add("disabled");
    a.setAttribute("aria-disabled", "true");
  }
}

// A plan made elsewhere (the viewer's replan, another page, the API): adopt its settings.
async function adoptPlan(planId, sceneId) {
  const r = await api(`/api/plans/${planId}`);
  if (!r.ok || S.pending) return;
  const plan = r.body;
  if (sceneId && sceneId !== S.sceneId) {
    if (!S.scenes.some((s) => s.id === sceneId)) await loadScenes();
    if (!(await selectScene(sceneId, { plan: false, waypoints: plan.waypoints }))) return;
  } else {
    map.setWaypoints(plan.waypoints);
  }
  if (S.pending) return;
  for (const [k, v] of Object.entries(plan.weights || {})) setSlider(k, v);
  for (const k of Object.keys(PARAM_DEFAULTS)) if (plan.params?.[k] != null) setSlider(k, plan.params[k]);
  const radio = document.querySelector(`input[name=planner][value="${plan.planner}"]`);
  if (radio) radio.checked = true;
  showPlan(plan);
}

// ---------------------------------------------------------------- playback (the viewer owns the clock)
function currentTime() {
  const p = S.playback;
  const tEnd = Number($("time").max) || 0;
  if (!p.playing) return p.t;
  return Math.min(tEnd, p.t + ((performance.now() - p.at) / 1000) * p.speed);
}

function poseAt(plan, t) {
  const s = plan?.samples;
  if (!s || !s.length) return null;
  const dt = plan.params?.dt || (s.length > 1 ? s[1].t - s[0].t : 1);
  const x = Math.max(0, Math.min((t - s[0].t) / dt, s.length - 1));
  const k = Math.min(Math.floor(x), s.length - 1), k1 = Math.min(k + 1, s.length - 1), u = x - k;
  const lerp = (a, b) => a + u * (b - a);
  const alerp = (a, b) => a + u * (((b - a + Math.PI) % (2 * Math.PI) + 2 * Math.PI) % (2 * Math.PI) - Math.PI);
  const A = s[k], B = s[k1];
  return {
    guide: [lerp(A.target.x, B.target.x), lerp(A.target.y, B.target.y), alerp(A.target.theta, B.target.theta)],
    camera: [lerp(A.camera.x, B.camera.x), lerp(A.camera.y, B.camera.y), alerp(A.camera.heading, B.camera.heading)],
  };
}

function drawPose() {
  const t = currentTime();
  if (!S.scrubbing) $("time").value = t;
  $("time-out").textContent = `${fmt(t)} s`;
  const play = $("play");
  const label = S.playback.playing ? "Pause" : "Play";
  if (play.getAttribute("aria-label") !== label) {
    play.setAttribute("aria-label", label);
    play.textContent = S.playback.playing ? "❚❚" : "▶";
  }
  map.setPose(poseAt(S.plan, t), S.plan?.params?.must_see_width ?? 2);
}

function frame() {
  if (S.plan) drawPose();
  requestAnimationFrame(frame);
}

function postPlayback(body) {
  return api("/api/viewer/playback", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) })
    .catch(() => {});
}

function togglePlay() {
  const p = S.playback;
  const tEnd = Number($("time").max) || 0;
  p.t = currentTime();
  p.at = performance.now();
  p.playing = !p.playing;
  if (p.playing && p.t >= tEnd - 1e-6) p.t = Number($("time").min) || 0;
  drawPose();
  postPlayback({ playing: p.playing, t: p.t });
}

function applyState(st) {
  if (!st) return;
  S.playback = { t: st.t, playing: st.playing, speed: st.speed, at: performance.now() };
  const sp = $("speed");
  if (String(st.speed) !== sp.value) {
    if (![...sp.options].some((o) => o.value === String(st.speed))) {
      const o = document.createElement("option"); o.value = String(st.speed); o.textContent = `${st.speed}×`; sp.appendChild(o);
    }
    sp.value = String(st.speed);
  }
  if (st.plan_id) S.marks.viewerShown[st.plan_id] ??= performance.now();
  if (st.plan_id && st.plan_id !== S.planId && !S.pending && !S.ownIds.has(st.plan_id)) {
    adoptPlan(st.plan_id, st.scene_id);
  }
}

// ---------------------------------------------------------------- events from the server
function connectEvents() {
  const es = new EventSource("/api/events");
  es.addEventListener("state", (e) => applyState(JSON.parse(e.data)));
  es.addEventListener("plan_created", (e) => {
    const ev = JSON.parse(e.data);
    if (ev.source === CLIENT_ID) return; // our own: handled by the POST's answer
  });
  es.onerror = () => { /* EventSource reconnects by itself; the 'hello' state resyncs */ };
}

// ---------------------------------------------------------------- upload
async function upload(files) {
  if (!files.length) return;
  const sceneExt = /\.(json|geojson|ya?ml|map)$/i;
  const main = [...files].find((f) => sceneExt.test(f.name)) || files[0];
  const fd = new FormData();
  fd.append("file", main, main.name);
  for (const f of files) if (f !== main) fd.append(`extra-${f.name}`, f, f.name);
  status(`Uploading ${main.name}…`, "busy");
  const r = await api("/api/scenes", { method: "POST", body: fd });
  if (!r.ok) { status(`Upload failed (${r.status}): ${errorText(r.body)}`, "bad"); return; }
  await loadScenes(r.body.id);
  await selectScene(r.body.id);
  if (!S.scene?.tour) status(`Uploaded “${r.body.name}”: click the map to add waypoints.`, "warn");
}

// ---------------------------------------------------------------- wiring
function wire() {
  buildWeightSliders();
  $("scene").addEventListener("change", (e) => selectScene(e.target.value));
  $("upload-btn").addEventListener("click", () => $("upload").click());
  $("upload").addEventListener("change", (e) => { upload(e.target.files); e.target.value = ""; });
  for (const r of document.querySelectorAll("input[name=planner]")) r.addEventListener("change", () => changed());
  $("wp-reset").addEventListener("click", () => { map.setWaypoints(S.scene?.tour?.waypoints || [], -1); changed(); });
  $("wp-clear").addEventListener("click", () => { map.setWaypoints([], -1); changed(); $("map").focus(); });
  $("play").addEventListener("click", togglePlay);
  const time = $("time");
  time.addEventListener("input", () => {
    S.scrubbing = true;
    S.playback.t = Number(time.value);
    S.playback.at = performance.now();
    drawPose();
    const now = performance.now();
    if (now - S.lastScrubPost > 50) { S.lastScrubPost = now; postPlayback({ t: S.playback.t }); }
  });
  time.addEventListener("change", () => { S.scrubbing = false; postPlayback({ t: Number(time.value) }); });
  $("speed").addEventListener("change", (e) => {
    S.playback.t = currentTime(); S.playback.at = performance.now(); S.playback.speed = Number(e.target.value);
    postPlayback({ speed: S.playback.speed, t: S.playback.t });
  });
  document.addEventListener("keydown", (e) => {
    if (e.key !== " " || e.ctrlKey || e.metaKey || e.altKey) return;
    const tag = e.target.tagName;
    if (tag === "BUTTON" || tag === "SELECT" || tag === "TEXTAREA" || tag === "A" ||
        (tag === "INPUT" && !["range", "radio"].includes(e.target.type))) return;
    e.preventDefault();
    togglePlay();
  });
}

async function viewerIframe() {
  const r = await api("/api/viewer");
  if (!r.ok || !r.body.enabled) {
    $("viewer").replaceWith(Object.assign(document.createElement("p"), { className: "help", textContent: "The 3D viewer is not running." }));
    return null;
  }
  S.viewerPort = r.body.port;
  // The viewer binds the service's host (127.0.0.1 by default); "localhost" may resolve to
  // ::1 first, which it does not listen on, so name it by its address. (Served as
  // "localhost", the page then also gets the 3D view in its own renderer process.)
  const host = location.hostname === "localhost" ? "127.0.0.1" : location.hostname;
  $("viewer").src = `${location.protocol}//${host}:${r.body.port}/`;
  return r.body.state;
}

async function main() {
  wire();
  await loadScenes();
  const st = await viewerIframe();
  connectEvents();
  if (st?.plan_id) {
    applyState({ ...st, plan_id: null });
    const r = await api(`/api/plans/${st.plan_id}`);
    if (r.ok) {
      await adoptPlan(st.plan_id, st.scene_id);
    } else {
      await selectScene(st.scene_id || S.scenes[0].id);
    }
  } else {
    await selectScene(st?.scene_id || S.scenes[0].id);
  }
  requestAnimationFrame(frame);
}

main().catch((e) => { S.marks.errors.push(String(e)); status(`Error: ${e.message}`, "bad"); });

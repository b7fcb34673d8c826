// camtrack page: pick a scene, place waypoints, tune, plan on every change, watch in 3D.
// Each tab is its own session (api.js); what is drawn, exported and shown in the viewer is the
// plan of the current inputs, or nothing with the reason.
import { $, fmt, h, num } from "./dom.js";
import { api, apiKey, errorText, fieldErrors, Offline, SESSION, setApiKey } from "./api.js";
import { History } from "./history.js";
import { MapView } from "./map.js";
import { DEFAULT_PLANNER, ParamPanel } from "./params.js";
import { Pip } from "./pip.js";
import { PlanQueue } from "./planner.js";
import { Playback, poseAt } from "./playback.js";
import { TourPanel } from "./tours.js";
import { ViewerEmbed } from "./viewer.js";

const STATE_KEY = "camtrack.state";
const S = {
  session: SESSION, scenes: [], sceneId: null, scene: null, plan: null, planId: null, planKey: null,
  pending: false, follow: null, marks: { changeAt: 0, drawn: [], viewerShown: {}, errors: [] },
};
window.__camtrack = S;

const history = new History();
const map = new MapView($("map"), {
  onChange: (wps, info) => waypointsChanged(info),
  onCursor: (p) => { $("coords").textContent = p ? `x ${p[0].toFixed(2)}  y ${p[1].toFixed(2)} ${S.scene?.units || ""}` : ""; },
  onView: () => scaleBar(),
});
window.__camtrack_map = map;
const params = new ParamPanel($("params"), $("weights"), (key, { final }) => inputsChanged({ coalesce: `p-${key}`, final, key }));
const pip = new Pip($("pip"));
const viewer = new ViewerEmbed($("viewer"), $("viewer-note"));
const playback = new Playback((t) => drawPose(t));
S.playback = playback;
const tours = new TourPanel({
  current: () => request(), say: (t, k) => status(t, k), open: (tour) => openTour(tour),
  saved: () => { if (S.plan && S.planKey === inputKey()) planNow({ draft: false }); },
});
const queue = new PlanQueue({
  onStart: () => spin(true),
  onResult: (r, job) => planAnswered(r, job),
  onOffline: (e, job) => { if (job.meta.key === inputKey()) clearPlan(`Offline: the server cannot be reached (${e.message}). Your edits are kept; they are planned when it answers.`, "bad", { offline: true }); },
  onSettled: () => { S.pending = false; spin(false); },
});

// ---------------------------------------------------------------- status and problems
function status(text, kind = "") { const s = $("status"); s.textContent = text; s.className = "status " + kind; }
function spin(on) { $("spinner").hidden = !on; $("cancel").hidden = !on; }
function problems(items) {
  const ul = $("problems");
  ul.replaceChildren(...items.map((t) => h("li", {}, t)));
  ul.hidden = !items.length;
}

function planSummary(plan, roundTripMs) {
  const st = plan.stats || {}, units = S.scene?.units || "units", n = plan.samples.length;
  const head = `${plan.status === "ok" ? "✓ ok" : "✗ " + plan.status} · planned in ${fmt(st.planning_ms ?? 0, 0)} ms` +
    ` · cost ${fmt(st.cost ?? 0)} · camera path ${fmt(st.camera_path_length ?? 0)} ${units} · ${n} samples`;
  const rt = roundTripMs != null ? ` · ${fmt(roundTripMs, 0)} ms round trip` : "";
  if (plan.status !== "ok" && plan.failure) return { text: `${head} — ${plan.failure.message}`, kind: "bad" };
  const rf = plan.replanned_from;
  const note = rf ? ` · replanned from t = ${fmt(rf.from_t)} s of plan ${rf.plan_id}` : "";
  const fitted = (plan.fitted || []).map((f) => { const u = f.unit ? " " + f.unit : "";
    return ` · ${f.param} fitted to ${fmt(f.value)}${u} (the default ${fmt(f.default)}${u} cannot follow this tour)`; }).join("");
  return { text: head + rt + note + fitted, kind: fitted ? "warn" : "" };
}

// ---------------------------------------------------------------- the inputs
function planner() { return document.querySelector("input[name=planner]:checked").value; }
function request() {
  const { params: p, weights } = params.request();
  return { scene_id: S.sceneId, waypoints: map.waypoints.map((q) => [q[0], q[1]]), weights, params: p, planner: planner() };
}
function inputKey() { return JSON.stringify(request()); }
function snapshot() { return { waypoints: map.waypoints, values: params.snapshot(), planner: planner() }; }

function restore(snap) {
  map.setWaypoints(snap.waypoints || [], -1);
  params.apply(snap.values || {});
  const radio = document.querySelector(`input[name=planner][value="${snap.planner || DEFAULT_PLANNER}"]`);
  if (radio) radio.checked = true;
  params.setPlanner(planner());
  loadForbidden();
  inputsChanged({ record: false });
}

function remember() {
  try { sessionStorage.setItem(STATE_KEY, JSON.stringify({ sceneId: S.sceneId, ...snapshot() })); } catch { /* private mode */ }
}

function updateUndo() { $("undo").disabled = !history.canUndo || !!S.follow; $("redo").disabled = !history.canRedo || !!S.follow; }
history.onChange = updateUndo;

// ---------------------------------------------------------------- planning
let timer = null;
function inputsChanged({ coalesce = null, record = true, key = null } = {}) {
  if (S.follow) return;
  if (record) history.push(snapshot(), { coalesce });
  remember();
  if (key === "guide_radius") loadForbidden();
  if (key === "queue") params.setPlanner(planner());
  S.marks.changeAt = performance.now();
  map.setErrors(new Map());
  problems([]);
  if (map.waypoints.length < 2) {
    queue.cancel();
    clearPlan(map.waypoints.length ? "A tour needs at least 2 waypoints: click the map to add another." :
      "No waypoints: click the map to add them (a tour needs at least 2).", "warn");
    return;
  }
  S.pending = true;
  markStale("Planning…");
  clearTimeout(timer);
  timer = setTimeout(() => planNow(), planner() === "bfp" ? 30 : 120);
}

function planNow({ draft = true } = {}) {
  timer = null;
  if (!S.scene || S.follow || map.waypoints.length < 2) return;
  S.pending = true;
  queue.request(request(), { draft, meta: { key: inputKey(), changeAt: S.marks.changeAt, t0: performance.now() } });
}

function markStale(text) {
  if (S.plan) { map.setStale(true); setExports(null); }
  status(text, "busy");
}

function planAnswered(r, job) {
  if (job.meta.key !== inputKey()) return; // an answer for inputs that are gone
  if (r.status === 401) { askKey(); clearPlan("The service needs an API key: enter it above.", "bad"); return; }
  if (!r.ok) { planRefused(r); return; }
  const plan = r.body;
  showPlan(plan, { roundTripMs: performance.now() - job.meta.t0, changeAt: job.meta.changeAt, key: job.meta.key });
  viewer.show(plan.id);
}

function planRefused(r) {
  const errs = fieldErrors(r.body);
  const marks = new Map(), lines = [];
  for (const e of errs) {
    if (e.loc[0] === "waypoints" && Number.isInteger(e.loc[1])) {
      const i = e.loc[1], msg = e.msg.replace(/^waypoint \d+ /, "");
      marks.set(i, msg);
      lines.push(`Waypoint ${i + 1}: ${msg}`);
    } else lines.push(`${e.loc.join(".") || "request"}: ${e.msg}`);
  }
  map.setErrors(marks);
  problems(lines.length ? lines : [errorText(r.body)]);
  clearPlan(`Cannot plan (${r.status}): ${lines[0] || errorText(r.body)}`, "bad");
}

/** The failure's suggestion as a button that applies it (a verified fix: planned ok). */
function offerFix(sug) {
  const b = $("apply-fix");
  b.hidden = !sug;
  if (!sug) return;
  b.textContent = `Apply ${sug.param} = ${sug.value}${sug.unit ? " " + sug.unit : ""}`;
  b.onclick = () => { params.apply({ [sug.param]: sug.value }); b.hidden = true; inputsChanged(); };
}

/** Nothing is drawn, exported or shown: the reason says why. */
function clearPlan(reason, kind = "warn", { offline = false } = {}) {
  offerFix(null);
  S.plan = null; S.planId = null; S.planKey = null; S.offline = offline;
  map.setPlan(null);
  setExports(null);
  pip.draw(null, 0.5, 0.3, true);
  status(reason, kind);
  viewer.clear();
}

function showPlan(plan, { roundTripMs = null, changeAt = null, key = null } = {}) {
  if (!S.follow && plan.fitted?.length) { // the sliders show what was planned: the same request now
    params.apply(Object.fromEntries(plan.fitted.map((f) => [f.param, f.value])));
    key = inputKey();
  }
  S.plan = plan; S.planId = plan.id; S.planKey = key; S.offline = false;
  map.setPlan(plan);
  const n = plan.samples.length;
  playback.span(n ? plan.samples[0].t : 0, n ? plan.samples[n - 1].t : 0, plan.params?.dt);
  const { text, kind } = planSummary(plan, roundTripMs);
  status(S.follow ? `Watching (read only) · ${text}` : text, kind);
  offerFix(S.follow ? null : plan.failure?.suggestion);
  setExports(plan.id);
  playback.render();
  const at = performance.now();
  S.marks.drawn.push({ id: plan.id, at, latency: changeAt ? at - changeAt : null });
  if (S.marks.drawn.length > 200) S.marks.drawn.shift();
}

function setExports(id) {
  const links = { export: "html", "export-mp4": "mp4", "export-gltf": "gltf", "export-csv": "csv", "export-json": "json" };
  for (const [elId, fmtName] of Object.entries(links)) {
    const a = $(elId);
    if (id) { a.href = `/api/plans/${id}/export?format=${fmtName}`; a.classList.remove("disabled"); a.removeAttribute("aria-disabled"); a.setAttribute("download", ""); }
    else { a.href = "#"; a.classList.add("disabled"); a.setAttribute("aria-disabled", "true"); a.removeAttribute("download"); }
  }
}

function drawPose(t) {
  const pose = poseAt(S.plan, t);
  map.setPose(pose, S.plan?.params?.must_see_width ?? 1);
  if ($("pip-on").checked && S.plan) pip.draw(pose, Math.min(1.0, Math.max(0.44, ((S.plan.params?.fov_half_angle_deg ?? 30) * Math.PI / 180) * 1.6)), S.plan.params?.guide_radius ?? 0.3);
}

// ---------------------------------------------------------------- waypoints
async function waypointsChanged({ final, index, coalesce }) {
  if (!final) { inputsChanged({ coalesce: `drag-${index}`, record: false }); return; }
  if (index >= 0 && map.waypoints[index] && map.inForbidden(map.waypoints[index])) await snap(index);
  inputsChanged({ coalesce: coalesce ?? null });
}

async function snap(i) {
  const r = await api(`/api/scenes/${encodeURIComponent(S.sceneId)}/snap`, { method: "POST",
    json: { points: [map.waypoints[i]], guide_radius: params.values.guide_radius ?? 0 } }).catch(() => null);
  const p = r?.ok ? r.body.points[0] : null;
  if (p && map.waypoints[i]) {
    const wps = map.waypoints.slice();
    wps[i] = p;
    map.setWaypoints(wps, i);
    S.snapped = i;
  }
}

let forbiddenTimer = null;
function loadForbidden() {
  clearTimeout(forbiddenTimer);
  forbiddenTimer = setTimeout(async () => {
    if (!S.sceneId) return;
    const r = await api(`/api/scenes/${encodeURIComponent(S.sceneId)}/standable?guide_radius=${params.values.guide_radius ?? 0}`).catch(() => null);
    if (r?.ok) map.setForbidden(r.body.forbidden);
  }, 120);
}

function scaleBar() {
  const sb = map.scale;
  if (!sb || !S.scene) return;
  $("scalebar").querySelector("i").style.width = `${sb.px}px`;
  $("scalebar").querySelector("span").textContent = `${num(sb.units)} ${S.scene.units || "units"} · grid ${num(map.gridStep)}`;
}

// ---------------------------------------------------------------- scenes and tours
async function loadScenes(selectId) {
  const r = await api("/api/scenes");
  if (!r.ok) throw new Error(errorText(r.body));
  S.scenes = r.body.items;
  const groups = { bundled: h("optgroup", { label: "Bundled" }), uploaded: h("optgroup", { label: "Uploaded" }) };
  for (const s of S.scenes) (s.bundled ? groups.bundled : groups.uploaded).append(h("option", { value: s.id }, `${s.name} (${s.id})`));
  $("scene").replaceChildren(groups.bundled, ...(groups.uploaded.children.length ? [groups.uploaded] : []));
  if (selectId) $("scene").value = selectId;
}

/** Open a scene with inputs (a tour, the tab's saved state) or the scene's own tour. */
async function selectScene(id, { waypoints = null, values = null, planner: pl = null, plan = true } = {}) {
  const [sc, df] = await Promise.all([api(`/api/scenes/${encodeURIComponent(id)}`), api(`/api/scenes/${encodeURIComponent(id)}/defaults`)]);
  if (!sc.ok || !df.ok) { status(`Cannot load scene ${id}: ${errorText(sc.ok ? df.body : sc.body)}`, "bad"); return false; }
  S.sceneId = id; S.scene = sc.body;
  $("scene").value = id;
  $("units-note").textContent = `in ${df.body.units || "scene units"}, s, deg`;
  queue.cancel();
  clearPlan("Planning…", "busy");
  map.setScene(S.scene);
  pip.setScene(S.scene);
  params.build(df.body);
  if (values) params.apply(values);
  const radio = document.querySelector(`input[name=planner][value="${pl || DEFAULT_PLANNER}"]`);
  if (radio) radio.checked = true;
  params.setPlanner(planner());
  map.setWaypoints(waypoints || S.scene.tour?.waypoints || [], -1);
  history.reset(snapshot());
  loadForbidden();
  if (plan) inputsChanged({ record: false });
  return true;
}

async function openTour(tour) {
  if (!S.scenes.some((s) => s.id === tour.scene_id)) await loadScenes();
  const values = { ...(tour.params || {}), ...(tour.weights || {}) };
  await selectScene(tour.scene_id, { waypoints: tour.waypoints, values, planner: tour.planner });
}

// ---------------------------------------------------------------- following and events
async function setFollow(target) {
  S.follow = target || null;
  map.readOnly = !!S.follow;
  params.setDisabled(!!S.follow);
  document.body.classList.toggle("following", !!S.follow);
  updateUndo();
  const st = await viewer.follow(S.follow);
  if (!S.follow) {
    const saved = JSON.parse(sessionStorage.getItem(STATE_KEY) || "null");
    await selectScene(saved?.sceneId || S.sceneId || S.scenes[0].id, saved ? { waypoints: saved.waypoints, values: saved.values, planner: saved.planner } : {});
  } else if (st?.watched_plan_id) await watchPlan(st.watched_plan_id);
  else clearPlan("Watching: nothing shown there yet.", "warn");
}

/** Draw a plan made elsewhere (followed), on whatever scene it names, inline ones included. */
let watching = null;
async function watchPlan(planId) {
  if (planId === watching || planId === S.planId) return;
  watching = planId;
  const [p, sc] = await Promise.all([api(`/api/plans/${planId}`), api(`/api/plans/${planId}/scene`)]);
  if (watching !== planId || !S.follow) return; // something newer is on its way, or following stopped
  watching = null;
  if (!p.ok || !sc.ok) { clearPlan(`Cannot show plan ${planId}: ${errorText(p.ok ? sc.body : p.body)}`, "bad"); return; }
  if (JSON.stringify(sc.body) !== JSON.stringify(S.scene)) { S.scene = sc.body; map.setScene(S.scene); pip.setScene(S.scene); }
  S.sceneId = p.body.scene_id;
  map.setWaypoints(p.body.waypoints || [], -1);
  showPlan(p.body);
}

/** A plan the viewer made for this session ("Replan from here"): adopt its inputs. */
async function adoptReplan(planId) {
  const r = await api(`/api/plans/${planId}`);
  if (!r.ok || S.pending) return;
  const plan = r.body;
  map.setWaypoints(plan.waypoints, -1);
  params.apply({ ...plan.weights });
  history.push(snapshot());
  remember();
  showPlan(plan, { key: inputKey() });
}

function applyState(st) {
  if (!st || (st.session && st.session !== SESSION)) return;
  playback.apply(st);
  if (st.plan_id) S.marks.viewerShown[st.plan_id] ??= performance.now();
  if (!st.plan_id || st.plan_id === S.planId) return;
  if (S.follow && (st.reason === "follow" || st.reason === "hello")) watchPlan(st.plan_id);
  else if (!S.follow && st.reason === "viewer") adoptReplan(st.plan_id);
}

function connectEvents() {
  const es = new EventSource(`/api/events?session=${encodeURIComponent(SESSION)}`);
  es.addEventListener("state", (e) => applyState(JSON.parse(e.data)));
  es.addEventListener("tour_saved", () => tours.refresh());
  es.addEventListener("tour_deleted", () => tours.refresh());
  es.onopen = () => { if (S.offline && !S.follow) inputsChanged({ record: false }); };
}

// ---------------------------------------------------------------- upload, keys, wiring
async function upload(files) {
  if (!files.length) return;
  const main = [...files].find((f) => /\.(json|geojson|ya?ml|map)$/i.test(f.name)) || files[0];
  const fd = new FormData();
  fd.append("file", main, main.name);
  for (const f of files) if (f !== main) fd.append(`extra-${f.name}`, f, f.name);
  status(`Uploading ${main.name}…`, "busy");
  const r = await api("/api/scenes", { method: "POST", body: fd }).catch((e) => ({ ok: false, status: 0, body: e.message }));
  if (r.status === 401) askKey();
  if (!r.ok) { status(`Upload failed (${r.status}): ${errorText(r.body)}`, "bad"); return; }
  await loadScenes(r.body.id);
  await selectScene(r.body.id);
  if (!S.scene?.tour) status(`Uploaded “${r.body.name}”: click the map to add waypoints.`, "warn");
}

function askKey() { $("apikey-row").hidden = false; $("apikey").focus(); }

function undoRedo(step) {
  const snap = step === "undo" ? history.undo() : history.redo();
  if (snap) restore(snap);
}

function wire() {
  $("scene").addEventListener("change", (e) => { tours.setCurrent(null); selectScene(e.target.value); });
  $("upload-btn").addEventListener("click", () => $("upload").click());
  $("upload").addEventListener("change", (e) => { upload(e.target.files); e.target.value = ""; });
  for (const r of document.querySelectorAll("input[name=planner]")) r.addEventListener("change", () => { params.setPlanner(planner()); inputsChanged(); });
  $("wp-reset").addEventListener("click", () => { map.setWaypoints(S.scene?.tour?.waypoints || [], -1); inputsChanged(); });
  $("wp-clear").addEventListener("click", () => { map.setWaypoints([], -1); inputsChanged(); $("map").focus(); });
  $("reset-defaults").addEventListener("click", () => { params.reset(); loadForbidden(); inputsChanged(); });
  $("cancel").addEventListener("click", () => { queue.cancel(); clearTimeout(timer); clearPlan("Planning cancelled: change an input to plan again.", "warn"); });
  $("undo").addEventListener("click", () => undoRedo("undo"));
  $("redo").addEventListener("click", () => undoRedo("redo"));
  $("zoom-in").addEventListener("click", () => map.zoomAt(1.4));
  $("zoom-out").addEventListener("click", () => map.zoomAt(1 / 1.4));
  $("zoom-fit").addEventListener("click", () => map.fit());
  viewer.fillFollow($("follow"), null, false);
  $("follow").addEventListener("focus", () => viewer.fillFollow($("follow"), S.follow));
  $("follow").addEventListener("change", (e) => setFollow(e.target.value));
  $("apikey").value = apiKey();
  $("apikey").addEventListener("change", async (e) => { setApiKey(e.target.value.trim()); await viewer.start(); if (!S.follow) inputsChanged({ record: false }); });
  $("pip-on").addEventListener("change", (e) => { $("pip-box").hidden = !e.target.checked; });
  window.addEventListener("online", () => { if (S.offline && !S.follow) inputsChanged({ record: false }); });
  document.addEventListener("keydown", (e) => {
    const tag = e.target.tagName, typing = tag === "TEXTAREA" || (tag === "INPUT" && ["text", "number", "password"].includes(e.target.type));
    if ((e.ctrlKey || e.metaKey) && !typing && (e.key === "z" || e.key === "Z" || e.key === "y")) {
      e.preventDefault();
      undoRedo(e.key === "y" || e.shiftKey ? "redo" : "undo");
      return;
    }
    if (e.key !== " " || e.ctrlKey || e.metaKey || e.altKey) return;
    if (tag === "BUTTON" || tag === "SELECT" || tag === "TEXTAREA" || tag === "A" || (tag === "INPUT" && !["range", "radio", "checkbox"].includes(e.target.type))) return;
    e.preventDefault();
    playback.toggle();
  });
}

function frame() { if (S.plan) playback.render(); requestAnimationFrame(frame); }

async function main() {
  wire();
  await loadScenes();
  const st = await viewer.start();
  if (st) playback.apply(st);
  connectEvents();
  const tourId = new URLSearchParams(location.search).get("tour");
  const saved = JSON.parse(sessionStorage.getItem(STATE_KEY) || "null");
  if (tourId && await tours.open(tourId)) { /* the tour is planned */ }
  else if (saved?.sceneId && S.scenes.some((s) => s.id === saved.sceneId)) {
    await selectScene(saved.sceneId, { waypoints: saved.waypoints, values: saved.values, planner: saved.planner });
  } else await selectScene(S.scenes.find((s) => s.id === "factory")?.id || S.scenes[0].id);
  tours.refresh();
  requestAnimationFrame(frame);
}

main().catch((e) => {
  S.marks.errors.push(String(e));
  status(e instanceof Offline ? "Offline: the server cannot be reached. Reload when it is back." : `Error: ${e.message}`, "bad");
});

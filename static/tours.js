// Tours you can keep: save, rename, list, open, delete, share a link, import and export the
// request JSON. Opening /?tour=<id> restores a tour and plans it.
import { $, download, h } from "./dom.js";
import { api, errorText } from "./api.js";
import { DEFAULT_PLANNER } from "./params.js";

export class TourPanel {
  /** app: {current() -> {scene_id, waypoints, weights, params, planner}, open(tour), say(text, kind), saved(tour)} */
  constructor(app) {
    this.app = app; this.tourId = null; this.tourName = "";
    $("tour-save").addEventListener("click", () => this.save(false));
    $("tour-save-new").addEventListener("click", () => this.save(true));
    $("tour-share").addEventListener("click", () => this.share());
    $("tour-export").addEventListener("click", () => this.exportJson());
    $("tour-import-btn").addEventListener("click", () => $("tour-import").click());
    $("tour-import").addEventListener("change", (e) => { this.importJson(e.target.files?.[0]); e.target.value = ""; });
    $("tour-list-btn").addEventListener("click", () => this.refresh());
  }

  setCurrent(tour) {
    this.tourId = tour?.id ?? null;
    this.tourName = tour?.name ?? "";
    $("tour-name").value = this.tourName;
    $("tour-share").disabled = !this.tourId;
    $("tour-current").textContent = this.tourId ? `Saved as “${this.tourName}”` : "Not saved";
  }

  async save(asNew) {
    const name = $("tour-name").value.trim() || "Untitled tour";
    const body = { name, ...this.app.current() };
    const put = this.tourId && !asNew;
    const r = await api(put ? `/api/tours/${this.tourId}` : "/api/tours", { method: put ? "PUT" : "POST", json: body }).catch((e) => ({ ok: false, body: String(e.message) }));
    if (!r.ok) { this.app.say(`Cannot save the tour: ${errorText(r.body)}`, "bad"); return null; }
    this.setCurrent(r.body);
    this.app.saved(r.body);
    this.app.say(`Saved “${r.body.name}”.`, "");
    this.refresh();
    return r.body;
  }

  link(id = this.tourId) { return `${location.origin}/?tour=${encodeURIComponent(id)}`; }

  async share() {
    if (!this.tourId) return;
    const url = this.link();
    $("tour-link").value = url;
    $("tour-link").hidden = false;
    $("tour-link").select();
    try { await navigator.clipboard.writeText(url); this.app.say("Link copied.", ""); } catch { this.app.say("Copy the link beside Share.", "warn"); }
  }

  exportJson() {
    const req = { ...this.app.current() };
    download(`${(this.tourName || "tour").replace(/[^\w.-]+/g, "_")}.request.json`, JSON.stringify(req, null, 1));
  }

  async importJson(file) {
    if (!file) return;
    let doc;
    try { doc = JSON.parse(await file.text()); } catch (e) { this.app.say(`Cannot read ${file.name}: not JSON`, "bad"); return; }
    if (!doc || typeof doc !== "object" || !doc.scene_id) { this.app.say(`${file.name}: a request with a scene_id is needed`, "bad"); return; }
    this.setCurrent(null);
    await this.app.open({ name: "", scene_id: doc.scene_id, waypoints: doc.waypoints || [], weights: doc.weights || {},
      params: doc.params || {}, planner: doc.planner || DEFAULT_PLANNER });
  }

  async refresh() {
    const list = $("tour-list");
    const r = await api("/api/tours?limit=50").catch(() => null);
    list.replaceChildren();
    if (!r?.ok) { list.append(h("li", { class: "help" }, "Cannot list the tours.")); return; }
    if (!r.body.items.length) list.append(h("li", { class: "help" }, "No saved tours yet."));
    for (const t of r.body.items) {
      const open = h("button", { type: "button", class: "linkish", title: `Open “${t.name}”`, onclick: () => this.open(t.id) }, t.name);
      const rename = h("button", { type: "button", title: "Rename", "aria-label": `Rename ${t.name}`, onclick: () => this.rename(t) }, "✎");
      const del = h("button", { type: "button", title: "Delete", "aria-label": `Delete ${t.name}`, onclick: () => this.remove(t) }, "🗑");
      list.append(h("li", { dataset: { id: t.id } }, open, h("small", {}, ` ${t.scene_id}`), rename, del));
    }
  }

  async open(id) {
    const r = await api(`/api/tours/${encodeURIComponent(id)}`).catch(() => null);
    if (!r?.ok) { this.app.say(`Cannot open tour ${id}: ${errorText(r?.body)}`, "bad"); return false; }
    this.setCurrent(r.body);
    await this.app.open(r.body);
    return true;
  }

  async rename(t) {
    const name = prompt("New name", t.name);
    if (!name || name.trim() === t.name) return;
    const r = await api(`/api/tours/${t.id}`, { method: "PUT", json: { name: name.trim(), scene_id: t.scene_id, waypoints: t.waypoints,
      weights: t.weights, params: t.params, planner: t.planner } }).catch(() => null);
    if (!r?.ok) { this.app.say(`Cannot rename: ${errorText(r?.body)}`, "bad"); return; }
    if (this.tourId === t.id) this.setCurrent(r.body);
    this.refresh();
  }

  async remove(t) {
    const r = await api(`/api/tours/${t.id}`, { method: "DELETE" }).catch(() => null);
    if (!r?.ok) { this.app.say(`Cannot delete: ${errorText(r?.body)}`, "bad"); return; }
    if (this.tourId === t.id) this.setCurrent(null);
    this.refresh();
  }
}

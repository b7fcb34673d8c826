// The embedded 3D viewer: this tab's own session in viser (a token in the websocket URL when the
// service has an API key), and the "follow" choice (watch another session or the API's plans).
import { $, h } from "./dom.js";
import { api, errorText } from "./api.js";

const MIN_VIEWPORT = 640;

export class ViewerEmbed {
  constructor(frame, note) {
    this.frame = frame; this.note = note; this.port = null; this.enabled = false;
    // viser lays its panel out as a bottom sheet below 576 px: give it a desktop-sized viewport,
    // scaled to the column, so its panel docks at the side and starts collapsed.
    new ResizeObserver(() => this.fit()).observe(frame.parentElement);
  }

  fit() {
    const col = this.frame.parentElement, W = col.clientWidth, H = col.clientHeight;
    if (!W || !H) return;
    const s = Math.min(1, W / MIN_VIEWPORT);
    Object.assign(this.frame.style, { width: `${W / s}px`, height: `${H / s}px`, transform: s < 1 ? `scale(${s})` : "" });
  }

  /** Load the viewer for this session; returns the session's viewer state (or null). */
  async start() {
    let r;
    try { r = await api("/api/viewer"); } catch { this._say("The 3D viewer cannot be reached (offline)."); return null; }
    if (!r.ok || !r.body.enabled) { this._say("The 3D viewer is not running."); return null; }
    this.enabled = true;
    this.port = r.body.port;
    const t = await api("/api/viewer/token", { method: "POST" }).catch(() => null);
    if (!t || !t.ok) {
      this._say(t && t.status === 401 ? "The 3D viewer needs the API key: enter it above." : `The 3D viewer: ${errorText(t?.body)}`);
      return r.body.state;
    }
    this.watchId = t.body.watch_id;
    // The viewer binds the service's host (127.0.0.1 by default); "localhost" may resolve to
    // ::1 first, which it does not listen on, so name it by its address.
    const host = location.hostname === "localhost" ? "127.0.0.1" : location.hostname;
    const ws = `${location.protocol === "https:" ? "wss" : "ws"}://${host}:${this.port}/?${t.body.query}`;
    this.frame.src = `${location.protocol}//${host}:${this.port}/?websocket=${encodeURIComponent(ws)}`;
    this.note.hidden = true;
    return r.body.state;
  }

  _say(text) { this.note.textContent = text; this.note.hidden = false; }

  async show(planId) {
    if (!this.enabled) return;
    await api("/api/viewer/show", { method: "POST", json: { plan_id: planId } }).catch(() => null);
  }

  async clear() {
    if (!this.enabled) return;
    await api("/api/viewer/clear", { method: "POST" }).catch(() => null);
  }

  async follow(target) {
    if (!this.enabled) return null;
    const r = await api("/api/viewer/follow", { method: "POST", json: { target } }).catch(() => null);
    return r?.ok ? r.body : null;
  }

  /** The <select> of what one can follow (`fetch`: with the sessions one can watch). */
  async fillFollow(select, current, fetch = true) {
    const r = fetch ? await api("/api/viewer/sessions").catch(() => null) : null;
    const items = r?.ok ? r.body.items : [];
    select.replaceChildren(h("option", { value: "" }, "my own session"), h("option", { value: "api" }, "the API's latest plan"),
      h("option", { value: "latest" }, "the latest plan anywhere"));
    for (const it of items.filter((x) => x.kind === "session")) {
      select.append(h("option", { value: it.id }, `session ${it.id.slice(1, 7)}: ${it.scene_name ?? it.scene_id ?? "?"}`));
    }
    select.value = current ?? "";
    if (select.value !== (current ?? "")) select.append(h("option", { value: current }, `session ${current}`)), (select.value = current);
  }
}

export function viewerPlaceholder() { return $("viewer-note"); }

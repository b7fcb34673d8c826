// Plan requests that respect the server: at most one in flight per page plus the newest waiting;
// a superseded request is aborted (the server then stops its search); a busy server (503) is
// asked again after its Retry-After, with the newest inputs only.
import { api, Offline } from "./api.js";

export class PlanQueue {
  /** cb: {onStart(), onResult(r, job), onOffline(err, job), onSettled()} */
  constructor(cb) { this.cb = cb; this.inflight = null; this.waiting = null; this.retry = null; this.seq = 0; }

  get busy() { return !!(this.inflight || this.waiting || this.retry); }

  /** Plan `body` (newest wins); `draft` sends X-Camtrack-Draft: 1. */
  request(body, { draft = true, meta = {} } = {}) {
    this.waiting = { body, draft, meta, seq: ++this.seq };
    if (this.retry) { clearTimeout(this.retry); this.retry = null; }
    if (this.inflight) this.inflight.ctl.abort(); // superseded: the pump sends the newest when it settles
    else this._pump();
  }

  /** Stop: abort what runs, forget what waits. */
  cancel() {
    this.waiting = null;
    if (this.retry) { clearTimeout(this.retry); this.retry = null; }
    if (this.inflight) { this.inflight.cancelled = true; this.inflight.ctl.abort(); }
    this.cb.onSettled?.();
  }

  async _pump() {
    if (this.inflight || !this.waiting) return;
    const job = this.waiting;
    this.waiting = null;
    const ctl = new AbortController();
    this.inflight = { ctl, job, cancelled: false };
    this.cb.onStart?.(job);
    const headers = job.draft ? { "x-camtrack-draft": "1" } : {};
    let r = null, offline = null;
    try {
      r = await api("/api/plans", { method: "POST", json: job.body, signal: ctl.signal, headers });
    } catch (e) {
      if (e instanceof Offline) offline = e;
      else if (e.name !== "AbortError") offline = e;
    }
    const me = this.inflight;
    this.inflight = null;
    if (!me.cancelled && !this.waiting) {
      if (offline) this.cb.onOffline?.(offline, job);
      else if (r && r.status === 503) {
        const after = Math.min(10, Math.max(0.25, Number(r.headers.get("retry-after")) || 1));
        this.waiting = job;
        this.retry = setTimeout(() => { this.retry = null; this._pump(); }, after * 1000);
        return;
      } else if (r) this.cb.onResult?.(r, job);
    }
    if (this.waiting) this._pump();
    else if (!this.retry) this.cb.onSettled?.();
  }
}

// Undo and redo of the tour's inputs (waypoints, parameters, weights, planner): snapshots.
export class History {
  constructor(limit = 200) { this.limit = limit; this.past = []; this.future = []; this.current = null; this.onChange = null; }

  /** The starting point (a new scene or tour): no undo before it. */
  reset(snapshot) { this.past = []; this.future = []; this.current = clone(snapshot); this._notify(); }

  /** Record a new state; `coalesce` merges it into the previous step (one slider drag). */
  push(snapshot, { coalesce = null } = {}) {
    const snap = clone(snapshot);
    if (this.current && same(snap, this.current)) return;
    const now = performance.now();
    if (coalesce && this.lastKey === coalesce && now - this.lastAt < 800 && this.past.length) {
      this.current = snap;
    } else {
      if (this.current) this.past.push(this.current);
      if (this.past.length > this.limit) this.past.shift();
      this.current = snap;
    }
    this.lastKey = coalesce; this.lastAt = now;
    this.future = [];
    this._notify();
  }

  undo() {
    if (!this.past.length) return null;
    this.future.push(this.current);
    this.current = this.past.pop();
    this.lastKey = null;
    this._notify();
    return clone(this.current);
  }

  redo() {
    if (!this.future.length) return null;
    this.past.push(this.current);
    this.current = this.future.pop();
    this.lastKey = null;
    this._notify();
    return clone(this.current);
  }

  get canUndo() { return this.past.length > 0; }
  get canRedo() { return this.future.length > 0; }
  _notify() { this.onChange?.(this); }
}

function clone(x) { return x == null ? x : JSON.parse(JSON.stringify(x)); }
function same(a, b) { return JSON.stringify(a) === JSON.stringify(b); }

// Playback of the shown plan: the page's own clock (the viewer's is this session's, kept in step
// through POST /api/viewer/playback and the session's state events), the pose at a time.
import { $, fmt } from "./dom.js";
import { api } from "./api.js";

export function poseAt(plan, t) {
  const s = plan?.samples;
  if (!s || !s.length) return null;
  const dt = plan.params?.dt || (s.length > 1 ? s[1].t - s[0].t : 1);
  const x = Math.max(0, Math.min((t - s[0].t) / dt, s.length - 1));
  const k = Math.min(Math.floor(x), s.length - 1), k1 = Math.min(k + 1, s.length - 1), u = x - k;
  const lerp = (a, b) => a + u * (b - a);
  const alerp = (a, b) => a + u * ((((b - a + Math.PI) % (2 * Math.PI)) + 2 * Math.PI) % (2 * Math.PI) - Math.PI);
  const A = s[k], B = s[k1];
  return {
    guide: [lerp(A.target.x, B.target.x), lerp(A.target.y, B.target.y), alerp(A.target.theta, B.target.theta)],
    camera: [lerp(A.camera.x, B.camera.x), lerp(A.camera.y, B.camera.y), alerp(A.camera.heading, B.camera.heading)],
  };
}

export class Playback {
  /** draw(t): draws the pose at t */
  constructor(draw) {
    this.draw = draw; this.t = 0; this.playing = false; this.speed = 4; this.at = performance.now();
    this.scrubbing = false; this.lastPost = 0; this.t0 = 0; this.t1 = 0;
    const time = $("time");
    $("play").addEventListener("click", () => this.toggle());
    time.addEventListener("input", () => {
      this.scrubbing = true; this.t = Number(time.value); this.at = performance.now(); this.render();
      const now = performance.now();
      if (now - this.lastPost > 50) { this.lastPost = now; this.post({ t: this.t }); }
    });
    time.addEventListener("change", () => { this.scrubbing = false; this.post({ t: Number(time.value) }); });
    $("speed").addEventListener("change", (e) => {
      this.t = this.now(); this.at = performance.now(); this.speed = Number(e.target.value);
      this.post({ speed: this.speed, t: this.t });
    });
  }

  /** A new plan spanning [t0, t1]: keep the time (clamped). */
  span(t0, t1, dt) {
    const time = $("time");
    this.t0 = t0; this.t1 = t1;
    time.min = t0; time.max = Math.max(t1, t0 + 0.1); time.step = Math.min(0.1, dt || 0.1);
    this.t = Math.min(Math.max(this.now(), t0), t1); this.at = performance.now();
    if (this.t >= t1) this.playing = false;
  }

  now() {
    if (!this.playing) return this.t;
    return Math.min(this.t1, this.t + ((performance.now() - this.at) / 1000) * this.speed);
  }

  post(body) { return api("/api/viewer/playback", { method: "POST", json: body }).catch(() => null); }

  toggle() {
    this.t = this.now(); this.at = performance.now(); this.playing = !this.playing;
    if (this.playing && this.t >= this.t1 - 1e-6) this.t = this.t0;
    this.render();
    this.post({ playing: this.playing, t: this.t });
  }

  /** The session's viewer state (its clock) from a state event. */
  apply(st) {
    this.t = st.t; this.playing = st.playing; this.speed = st.speed; this.at = performance.now();
    const sp = $("speed");
    if (String(st.speed) !== sp.value) {
      if (![...sp.options].some((o) => o.value === String(st.speed))) sp.append(new Option(`${st.speed}×`, String(st.speed)));
      sp.value = String(st.speed);
    }
  }

  render() {
    const t = this.now();
    if (!this.scrubbing) $("time").value = t;
    $("time-out").textContent = `${fmt(t)} s`;
    const play = $("play"), label = this.playing ? "Pause" : "Play";
    if (play.getAttribute("aria-label") !== label) { play.setAttribute("aria-label", label); play.textContent = this.playing ? "❚❚" : "▶"; }
    this.draw(t);
  }
}

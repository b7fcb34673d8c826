// Talking to the service: every request names this tab's session (X-Camtrack-Session) and,
// when the service has one, the API key the user gave (kept for this tab only).
const SESSION_KEY = "camtrack.session";
const APIKEY_KEY = "camtrack.apiKey";

function newId() {
  return (crypto.randomUUID?.() || `${Date.now().toString(36)}-${Math.random().toString(36).slice(2)}`).slice(0, 36);
}

/** This tab's session id: made once per tab, kept across reloads of that tab (sessionStorage). */
export const SESSION = (() => {
  try {
    let id = sessionStorage.getItem(SESSION_KEY);
    if (!id) { id = newId(); sessionStorage.setItem(SESSION_KEY, id); }
    return id;
  } catch { return newId(); }
})();

export function apiKey() { try { return sessionStorage.getItem(APIKEY_KEY) || ""; } catch { return ""; } }
export function setApiKey(k) { try { sessionStorage.setItem(APIKEY_KEY, k || ""); } catch { /* private mode */ } }

export class Offline extends Error {}

/** fetch with the session headers; {ok, status, body, headers}. Network failures throw Offline
 *  (AbortError passes through). */
export async function api(path, { method = "GET", body, json, signal, headers = {}, raw = false } = {}) {
  const hdr = { "x-camtrack-session": SESSION, "x-camtrack-client": SESSION, ...headers };
  const key = apiKey();
  if (key) hdr["x-api-key"] = key;
  if (json !== undefined) { hdr["content-type"] = "application/json"; body = JSON.stringify(json); }
  let r;
  try {
    r = await fetch(path, { method, body, signal, headers: hdr });
  } catch (e) {
    if (e.name === "AbortError") throw e;
    throw new Offline(e.message || "network error");
  }
  if (raw) return r;
  const ct = r.headers.get("content-type") || "";
  let out = null;
  try { out = ct.includes("json") ? await r.json() : await r.text(); } catch { out = null; }
  return { ok: r.ok, status: r.status, body: out, headers: r.headers };
}

/** Field errors of a 422 as [{loc: [...], msg}] (loc without "body"), else []. */
export function fieldErrors(body) {
  const d = body?.detail;
  if (!Array.isArray(d)) return [];
  return d.map((x) => ({ loc: (x.loc || []).filter((p) => p !== "body"), msg: String(x.msg ?? "") }));
}

export function errorText(body) {
  if (!body) return "request failed";
  const d = body.detail ?? body;
  if (Array.isArray(d)) return d.map((x) => `${(x.loc || []).filter((p) => p !== "body").join(".") || "request"}: ${x.msg}`).join("; ");
  if (typeof d === "object") return String(d.message || d.error || JSON.stringify(d));
  return String(d);
}

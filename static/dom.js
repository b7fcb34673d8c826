// Small DOM helpers. User text is always set as text (textContent / text nodes), never as markup.
export const $ = (id) => document.getElementById(id);

/** h("button", {class: "x", onclick: fn, title: "..."}, "label", child...) */
export function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith("on") && typeof v === "function") e.addEventListener(k.slice(2), v);
    else if (k === "class") e.className = v;
    else if (k === "dataset") Object.assign(e.dataset, v);
    else if (k in e && typeof v !== "string") e[k] = v;
    else e.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

/** A number as people read it: no float noise, never rounded away (0.3 stays 0.3). */
export function num(v, maxDigits = 6) {
  if (v === null || v === undefined || !Number.isFinite(Number(v))) return "";
  const n = Number(v);
  return String(Number(n.toPrecision(Math.max(1, Math.min(15, maxDigits + Math.max(0, Math.ceil(Math.log10(Math.abs(n) + 1))))))));
}

export function fmt(v, d = 1) { return Number(v).toFixed(d); }

/** Save text as a file the browser downloads. */
export function download(name, text, type = "application/json") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h("a", { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

// Small DOM helpers shared by the views.
import { humanize, near, toast } from "./notify.js";

export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") el.className = v;
    else if (k === "dataset") Object.assign(el.dataset, v);
    else if (k.startsWith("on")) el.addEventListener(k.slice(2), v);
    else if (k === "text") el.textContent = v;
    else el.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

// The page's message: a toast that stays in view until dismissed (notify.js).
export function showMessage(text, error = false) {
  toast(text, error ? "error" : "info");
}

export function fmt(x, digits = 3) {
  return x === null || x === undefined ? "∞" : Number(x).toFixed(digits);
}

// A number as an engineer writes it, exactly (no digit lost): plain from 0.001 up to a
// million, else in exponent form (1e8, 2.5e-5), never 100000000.
export function engineering(x) {
  if (x === null || x === undefined || x === "") return "";
  const n = Number(x);
  if (!Number.isFinite(n)) return String(x);
  const a = Math.abs(n);
  if (n === 0 || (a >= 1e-3 && a < 1e6)) return String(n);
  return n.toExponential().replace("e+", "e");
}

// Widen a number field to show its whole value (about 0.62 em a character, room for the
// spinner), never narrower than the stylesheet's 6.5 em.
export function fitWidth(input) {
  const chars = Math.max(input.value.length, (input.placeholder || "").length);
  input.style.width = `${Math.max(6.5, 0.62 * chars + 2.4)}em`;
  return input;
}

export function numberInput(value, label, path, step = "any") {
  return h("input", { type: "number", step, value: value ?? "", "aria-label": label,
                      dataset: { path } });
}

// A modal prompt using <dialog>: fields [{name, label, value, type, options, onchange}] →
// values or null (a select's value picks its option; its onchange gets the value picked).
export function ask(title, text, fields = [], okLabel = "OK") {
  const dialog = document.getElementById("dialog");
  document.getElementById("dialog-title").textContent = title;
  document.getElementById("dialog-text").textContent = text;
  const box = document.getElementById("dialog-fields");
  box.replaceChildren(...fields.map((f) => {
    const input = f.options
      ? h("select", { name: f.name, id: `dlg-${f.name}`, onchange: f.onchange && ((e) => f.onchange(e.target.value)) },
          f.options.map((o) => h("option", { value: o.value, text: o.label, selected: o.value === f.value })))
      : h("input", { name: f.name, id: `dlg-${f.name}`, type: f.type || "text", value: f.value ?? "",
                     // a number field takes any real number (G2.5, G16, 1e8), not steps from its value
                     ...(f.type === "number" ? { step: "any" } : {}) });
    return h("p", {}, h("label", { for: `dlg-${f.name}`, text: `${f.label} ` }), input);
  }));
  document.getElementById("dialog-ok").textContent = okLabel;
  return new Promise((resolve) => {
    dialog.addEventListener("close", () => {
      if (dialog.returnValue !== "ok") return resolve(null);
      const out = {};
      for (const f of fields) out[f.name] = document.getElementById(`dlg-${f.name}`).value;
      resolve(out);
    }, { once: true });
    dialog.showModal();
    const first = box.querySelector("input, select") || document.getElementById("dialog-ok");
    first.focus();
  });
}

// An event handler that shows any error instead of losing it: in words, next to the control
// that was used (and as a toast, unless it was already told there).
export function guard(fn) {
  return async (...args) => {
    const anchor = args[0] && args[0].currentTarget instanceof Element ? args[0].currentTarget : null;
    try {
      await fn(...args);
    } catch (err) {
      const text = humanize(err);
      if (!err?.shown) near(anchor, text, "error");
      if (!(err instanceof TypeError)) showMessage(text, true); // a lost server has its own toast
      if (!(err && err.status) && !(err instanceof TypeError)) console.error(err);
    }
  };
}

// Feedback where the user is looking, shared by every view:
// - toast(): the page's message (#message), fixed in view, kept until dismissed;
// - near(): a message right beside the control that was used (the button pressed);
// - markStale()/clearStale(): a result that no longer matches the inputs is dimmed and says why;
// - humanize(): an error in words (network failures, field paths as rows, hints);
// - the connection watch: when the server cannot be reached, say so, poll /api/health and
//   let waiting requests retry once it answers again (views recover without a reload).

const RETRY_MS = [500, 1000, 2000, 3000, 5000]; // back-off between health polls, then 5 s

// ----------------------------------------------------------------------------- toast

export function toast(text, kind = "info") {
  const el = document.getElementById("message");
  if (!el) return;
  if (!text) {
    el.hidden = true;
    return;
  }
  const dismiss = document.createElement("button");
  dismiss.type = "button";
  dismiss.className = "dismiss";
  dismiss.setAttribute("aria-label", "Dismiss this message");
  dismiss.textContent = "✕";
  dismiss.addEventListener("click", () => { el.hidden = true; });
  const body = document.createElement("span");
  body.className = "text";
  body.textContent = text;
  el.replaceChildren(body, dismiss);
  el.className = `message toast ${kind}`;
  el.dataset.kind = kind;
  el.hidden = false;
}

// ----------------------------------------------------------------------------- near the action

// A message beside ``anchor`` (a button or field): one per anchor, replaced by the next one.
export function near(anchor, text, kind = "info") {
  if (!anchor || !anchor.isConnected) return null;
  const key = anchor.id || "";
  let box = anchor.parentElement.querySelector(`:scope > .near-message[data-for="${CSS.escape(key)}"]`);
  if (!text) {
    box?.remove();
    return null;
  }
  if (!box) {
    box = document.createElement("span");
    box.className = "near-message";
    box.dataset.for = key;
    box.setAttribute("role", kind === "error" ? "alert" : "status");
    if (key) box.id = `${key}-feedback`;
    anchor.after(box);
  }
  box.classList.toggle("error", kind === "error");
  box.dataset.kind = kind;
  box.textContent = text;
  if (box.id) anchor.setAttribute("aria-describedby", box.id);
  return box;
}

// ----------------------------------------------------------------------------- stale results

// Dim a result (chart, table) whose inputs changed or whose refresh failed, and say why.
export function markStale(el, reason) {
  if (!el) return;
  el.classList.add("stale");
  el.dataset.stale = reason;
  el.setAttribute("aria-describedby", `${el.id}-stale`);
  let note = document.getElementById(`${el.id}-stale`);
  if (!note) {
    note = document.createElement("p");
    note.id = `${el.id}-stale`;
    note.className = "stale-note";
    note.setAttribute("role", "status");
    el.before(note);
  }
  note.textContent = `Out of date: ${reason}. The result below is from the previous run.`;
}

export function clearStale(el) {
  if (!el) return;
  el.classList.remove("stale");
  delete el.dataset.stale;
  el.removeAttribute("aria-describedby");
  document.getElementById(`${el.id}-stale`)?.remove();
}

// Run ``fn`` for ``button`` whose results are the elements ``ids``: a failure is told next
// to the button and marks those results stale; a success clears the marks and, given
// ``done``, says so beside the button.
export async function runFor(button, ids, fn, done) {
  const results = ids.map((id) => document.getElementById(id)).filter(Boolean);
  near(button, "");
  try {
    const out = await fn();
    for (const el of results) clearStale(el);
    if (done) near(button, typeof done === "function" ? done(out) : done);
    return out;
  } catch (err) {
    const text = humanize(err);
    near(button, text, "error");
    for (const el of results) if (el.childElementCount || el.data) markStale(el, text);
    throw Object.assign(err, { shown: true });
  }
}

// ----------------------------------------------------------------------------- errors in words

const LISTS = { bodies: "Bodies", elements: "Elements", rotors: "Rotors", loads: "Loads", outputs: "Outputs" };
const AXES = ["x", "y", "z"];

// 'bodies[3].inertia[0][1]' → 'Bodies, row 4, inertia (xy)'; other paths as they are.
export function pathInWords(path) {
  const m = /^(?:machine\.)?(bodies|elements|rotors|loads|outputs)\[(\d+)\](?:\.(.*))?$/.exec(path || "");
  if (!m) return path || "";
  const [, list, index, rest] = m;
  let field = "";
  if (rest) {
    const idx = [...rest.matchAll(/\[(\d+)\]/g)].map((x) => AXES[Number(x[1])] ?? x[1]);
    field = rest.replace(/\[\d+\]/g, "").replaceAll("_", " ").replaceAll(".", " ");
    if (idx.length) field += ` (${idx.join("")})`;
  }
  return `${LISTS[list]}, row ${Number(index) + 1}${field ? `, ${field}` : ""}`;
}

// One detail item in words: 'Bodies, row 4, inertia: not positive definite — the products …'.
export function detailInWords({ path, rule, hint }) {
  const where = pathInWords(path);
  return `${where ? `${where}: ` : ""}${rule}${hint ? ` — ${hint}` : ""}`;
}

export function isNetworkError(err) {
  return err instanceof TypeError || (err && err.network === true);
}

export function humanize(err) {
  if (isNetworkError(err)) {
    return err.notRepeated
      ? "The server cannot be reached: nothing was saved. Try again when it is back."
      : "The server cannot be reached; retrying…";
  }
  if (err && err.status && err.detail && err.detail.length) {
    if (err.status === 401) return "Your session has ended: sign in again.";
    return err.detail.map(detailInWords).join("; ");
  }
  if (err && err.status === 503) return "The server is busy; try again in a moment.";
  return err && err.message ? err.message : String(err);
}

// ----------------------------------------------------------------------------- connection

let offlineSince = null;
let waiters = [];

function healthy() {
  return fetch("/api/health", { credentials: "same-origin", cache: "no-store" })
    .then((r) => r.ok)
    .catch(() => false);
}

async function watch() {
  for (let attempt = 0; ; attempt++) {
    await new Promise((resolve) => setTimeout(resolve, RETRY_MS[Math.min(attempt, RETRY_MS.length - 1)]));
    if (await healthy()) break;
  }
  offlineSince = null;
  document.body.dataset.connection = "online";
  toast("The server is back.", "info");
  const ready = waiters;
  waiters = [];
  for (const resolve of ready) resolve();
  window.dispatchEvent(new Event("mv:online"));
}

// A request failed on the network: tell the user once and start polling for the server.
export function serverUnreachable() {
  if (offlineSince === null) {
    offlineSince = Date.now();
    document.body.dataset.connection = "offline";
    toast("The server cannot be reached; retrying…", "error");
    watch();
  }
}

// Resolves when the server answers again (at once if it is not known to be away).
export function whenOnline() {
  if (offlineSince === null) return Promise.resolve();
  return new Promise((resolve) => waiters.push(resolve));
}

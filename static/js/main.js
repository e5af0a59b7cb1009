// Entry point: machine list and actions, tabs, and the views.
import { api, ApiError, getJSON } from "./api.js";
import { ask, h, showMessage } from "./ui.js";
import { humanize } from "./notify.js";
import { state, load, clear, onChange } from "./state.js";
import * as editor from "./editor.js";
import * as modes from "./modes.js";
import * as response from "./response.js";
import * as operating from "./operating.js";
import * as snapshots from "./snapshots.js";
import * as condition from "./condition.js";
import * as historyView from "./history.js";
import * as fleet from "./fleet.js";

const views = { fleet, editor, modes, response, operating, snapshots, condition, history: historyView };
let current = "editor";

export async function refreshList(selectId = state.id, mode = "push") {
  const machines = await getJSON("/api/machines");
  const select = document.getElementById("machine-select");
  select.replaceChildren(...machines.map((m) => h("option", { value: m.id, text: m.name })));
  if (!machines.length) {
    clear();
    showMessage("No machines stored: create one with New machine… (FD-3, a template or a blank machine).");
    return;
  }
  const id = machines.some((m) => m.id === selectId) ? selectId : machines[0].id;
  select.value = String(id);
  await load(id);
  syncUrl(mode);
}

// The URL holds the machine and the view (/?machine=3&view=modes): reload, Back and a shared
// link return to the same place. "push" adds a history entry, "replace" rewrites the current
// one, "none" leaves the URL alone (while following Back/Forward).
function syncUrl(mode) {
  if (mode === "none") return;
  const query = new URLSearchParams();
  if (state.id) query.set("machine", state.id);
  query.set("view", current);
  const url = `?${query}`;
  if (location.search === url) return;
  const entry = { machine: state.id, view: current };
  if (mode === "push") window.history.pushState(entry, "", url);
  else window.history.replaceState(entry, "", url);
}

function showView(name, mode = "push") {
  current = name;
  for (const tab of document.querySelectorAll("nav [role=tab]")) {
    const selected = tab.dataset.view === name;
    tab.setAttribute("aria-selected", selected ? "true" : "false");
    tab.tabIndex = selected ? 0 : -1; // roving tabindex: Tab leaves the tab list
  }
  for (const key of Object.keys(views)) {
    document.getElementById(`view-${key}`).hidden = key !== name;
  }
  syncUrl(mode);
  if (state.id) render(name);
}

// ARIA tabs pattern: arrow keys, Home and End move along the tabs and open the one reached.
function onTabKey(event) {
  const tabs = [...document.querySelectorAll("nav [role=tab]")];
  const at = tabs.indexOf(event.target);
  const next = { ArrowRight: at + 1, ArrowLeft: at - 1, Home: 0, End: tabs.length - 1 }[event.key];
  if (at < 0 || next === undefined) return;
  event.preventDefault();
  const tab = tabs[(next + tabs.length) % tabs.length];
  tab.focus();
  showView(tab.dataset.view);
}

// the landing page (no machine, no view) is the fleet; a link naming only a machine opens
// its editor
function viewFromUrl() {
  const query = new URLSearchParams(location.search);
  const name = query.get("view");
  if (Object.hasOwn(views, name ?? "")) return name;
  return query.get("machine") ? "editor" : "fleet";
}

function machineFromUrl() {
  return Number(new URLSearchParams(location.search).get("machine")) || null;
}

// Each render marks its panel: data-state is "loading" until the view's show() settles, then
// "ready" (or "error"); data-for names the machine revision shown. Only the latest render of
// a panel marks it, so an older render finishing late never claims the panel is ready.
const renders = {};
function render(name) {
  const panel = document.getElementById(`view-${name}`);
  const seq = (renders[name] = (renders[name] || 0) + 1);
  panel.dataset.state = "loading";
  return run(async () => {
    try {
      await views[name].show(panel);
      if (seq === renders[name]) {
        panel.dataset.for = `${state.id}:${state.revision}`;
        panel.dataset.state = "ready";
      }
    } catch (err) {
      if (seq === renders[name]) panel.dataset.state = "error";
      throw err;
    }
  });
}

export async function run(fn) {
  try {
    await fn();
  } catch (err) {
    if (err instanceof TypeError) return; // the server is away: notify.js says so and retries
    showMessage(humanize(err), true);
    if (!(err instanceof ApiError)) console.error(err);
  }
}

// The first sentence of a preset's description (at most about 240 characters), for the dialog.
function summary(text) {
  const first = (text || "").split(/(?<=\.)\s/)[0];
  return first.length > 240 ? `${first.slice(0, first.lastIndexOf(" ", 237))}…` : first;
}

// A new machine from a bundled preset: FD-3, a design template, or the blank machine. The
// name follows the preset picked until the user types one.
async function newFromPreset() {
  if (!editor.confirmDiscard("open another machine")) return;
  const presets = await getJSON("/api/presets");
  const lead = "Start from FD-3, a design template or a blank machine. ";
  const byName = Object.fromEntries(presets.map((p) => [p.name, p]));
  let suggested = `${presets[0].machine} (new)`;
  const picked = (name) => {
    const p = byName[name];
    document.getElementById("dialog-text").textContent = lead + summary(p.description);
    const field = document.getElementById("dlg-name");
    if (field.value === suggested) field.value = `${p.machine} (new)`;
    suggested = `${p.machine} (new)`;
  };
  const answer = await ask("New machine", lead + summary(presets[0].description), [
    { name: "preset", label: "Preset", options: presets.map((p) => ({ value: p.name, label: p.machine })), onchange: picked },
    { name: "name", label: "Name", value: suggested },
  ], "Create");
  if (!answer) return;
  const definition = await getJSON(`/api/presets/${answer.preset}`);
  const { data } = await api("/api/machines", { method: "POST", body: { ...definition, name: answer.name } });
  await refreshList(data.id);
  showMessage(`Created '${data.name}'.`);
}

async function copyMachine() {
  if (!state.id || !editor.confirmDiscard("open the copy")) return;
  const answer = await ask("Copy machine", `Copy '${state.name}' with its current definition.`,
    [{ name: "name", label: "Name of the copy", value: `${state.name} (copy)` }], "Copy");
  if (!answer) return;
  const { data } = await api("/api/machines", { method: "POST", body: { ...state.definition, name: answer.name } });
  await refreshList(data.id);
  showMessage(`Copied to '${data.name}'.`);
}

async function renameMachine() {
  if (!state.id || !editor.confirmDiscard("rename the machine")) return;
  const answer = await ask("Rename machine", "", [{ name: "name", label: "New name", value: state.name }], "Rename");
  if (!answer) return;
  const { data } = await api(`/api/machines/${state.id}`, {
    method: "PUT", body: { ...state.definition, name: answer.name }, headers: { "If-Match": state.etag },
  });
  await refreshList(data.id);
  showMessage(`Renamed to '${data.name}' (revision ${data.revision}).`);
}

async function deleteMachine() {
  if (!state.id || !editor.confirmDiscard("delete the machine")) return;
  const answer = await ask("Delete machine",
    `Delete '${state.name}' with all its revisions and snapshots? This cannot be undone.`, [], "Delete");
  if (!answer) return;
  await api(`/api/machines/${state.id}`, { method: "DELETE" });
  const name = state.name;
  await refreshList(null);
  showMessage(`Deleted '${name}'.`);
}

async function showWhoami() {
  const me = await getJSON("/api/whoami");
  document.getElementById("whoami").textContent = `${me.name} (${me.role})`;
}

async function signOut() {
  await api("/logout", { method: "POST" });
  window.location.assign("/login");
}

function init() {
  for (const tab of document.querySelectorAll("nav [role=tab]")) {
    tab.addEventListener("click", () => showView(tab.dataset.view));
    tab.addEventListener("keydown", onTabKey);
  }
  document.getElementById("machine-select").addEventListener("change", (e) => run(async () => {
    if (!editor.confirmDiscard("switch machine")) {
      e.target.value = String(state.id); // stay on this machine, edits kept
      return;
    }
    await load(Number(e.target.value));
    syncUrl("push");
  }));
  window.addEventListener("popstate", () => run(async () => {
    const wanted = machineFromUrl();
    showView(viewFromUrl(), "none");
    if (wanted && wanted !== state.id) {
      if (!editor.confirmDiscard("go back to another machine")) {
        syncUrl("push"); // stay, edits kept: the URL names this machine again
        return;
      }
      document.getElementById("machine-select").value = String(wanted);
      await load(wanted);
    }
  }));
  document.getElementById("new-machine").addEventListener("click", () => run(newFromPreset));
  document.getElementById("copy-machine").addEventListener("click", () => run(copyMachine));
  document.getElementById("rename-machine").addEventListener("click", () => run(renameMachine));
  document.getElementById("delete-machine").addEventListener("click", () => run(deleteMachine));
  document.getElementById("sign-out").addEventListener("click", () => run(signOut));
  run(showWhoami);
  // after an outage, a view whose render failed renders again by itself
  window.addEventListener("mv:online", () => {
    if (state.id && document.getElementById(`view-${current}`).dataset.state === "error") render(current);
  });
  onChange((s) => {
    document.getElementById("machine-meta").textContent = s.id ? `revision ${s.revision}` : "";
    if (s.id) render(current);
  });
  // reloading or leaving the page would lose unsaved edits: the browser asks first
  window.addEventListener("beforeunload", (e) => {
    if (editor.isDirty()) {
      e.preventDefault();
      e.returnValue = "";
    }
  });
  // a link may name the machine and the view: /?machine=3&view=modes
  showView(viewFromUrl(), "none");
  run(() => refreshList(machineFromUrl(), "replace"));
}

init();

// Entry point: machine list and actions, tabs, and the views.
import { api, ApiError, getJSON } from "./api.js";
import { ask, h, showMessage } from "./ui.js";
import { state, load, clear, onChange } from "./state.js";
import * as editor from "./editor.js";
import * as modes from "./modes.js";
import * as response from "./response.js";
import * as operating from "./operating.js";
import * as snapshots from "./snapshots.js";
import * as condition from "./condition.js";
import * as historyView from "./history.js";

const views = { editor, modes, response, operating, snapshots, condition, history: historyView };
let current = "editor";

export async function refreshList(selectId = state.id) {
  const machines = await getJSON("/api/machines");
  const select = document.getElementById("machine-select");
  select.replaceChildren(...machines.map((m) => h("option", { value: m.id, text: m.name })));
  if (!machines.length) {
    clear();
    showMessage("No machines stored: create one from a preset.");
    return;
  }
  const id = machines.some((m) => m.id === selectId) ? selectId : machines[0].id;
  select.value = String(id);
  await load(id);
}

function showView(name) {
  current = name;
  for (const tab of document.querySelectorAll("nav [role=tab]")) {
    tab.setAttribute("aria-selected", tab.dataset.view === name ? "true" : "false");
  }
  for (const key of Object.keys(views)) {
    document.getElementById(`view-${key}`).hidden = key !== name;
  }
  if (state.id) run(() => views[name].show(document.getElementById(`view-${name}`)));
}

export async function run(fn) {
  try {
    await fn();
  } catch (err) {
    showMessage(err instanceof ApiError ? err.message : String(err), true);
    if (!(err instanceof ApiError)) console.error(err);
  }
}

async function newFromPreset() {
  if (!editor.confirmDiscard("open another machine")) return;
  const presets = await getJSON("/api/presets");
  const answer = await ask("New machine", "Start from a bundled preset.", [
    { name: "preset", label: "Preset", options: presets.map((p) => ({ value: p.name, label: p.machine })) },
    { name: "name", label: "Name", value: `${presets[0].machine} (new)` },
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

function init() {
  for (const tab of document.querySelectorAll("nav [role=tab]")) {
    tab.addEventListener("click", () => showView(tab.dataset.view));
  }
  document.getElementById("machine-select").addEventListener("change", (e) => run(async () => {
    if (!editor.confirmDiscard("switch machine")) {
      e.target.value = String(state.id); // stay on this machine, edits kept
      return;
    }
    await load(Number(e.target.value));
    window.history.replaceState(null, "", `?machine=${state.id}`);
  }));
  document.getElementById("new-machine").addEventListener("click", () => run(newFromPreset));
  document.getElementById("copy-machine").addEventListener("click", () => run(copyMachine));
  document.getElementById("rename-machine").addEventListener("click", () => run(renameMachine));
  document.getElementById("delete-machine").addEventListener("click", () => run(deleteMachine));
  onChange((s) => {
    document.getElementById("machine-meta").textContent = s.id ? `revision ${s.revision}` : "";
    if (s.id) run(() => views[current].show(document.getElementById(`view-${current}`)));
  });
  // reloading or leaving the page would lose unsaved edits: the browser asks first
  window.addEventListener("beforeunload", (e) => {
    if (editor.isDirty()) {
      e.preventDefault();
      e.returnValue = "";
    }
  });
  // a link may name the machine: /?machine=3
  const wanted = Number(new URLSearchParams(location.search).get("machine")) || null;
  run(() => refreshList(wanted));
}

init();

// The machine being worked on, shared by the views; views re-render on change.
import { api } from "./api.js";

const listeners = new Set();
// dofLabels: the API's labels of the machine's coordinates (built in one place, the core)
export const state = { id: null, etag: null, revision: null, definition: null, name: "", dofLabels: [] };

export function onChange(fn) {
  listeners.add(fn);
}

export async function load(id) {
  const { data, headers } = await api(`/api/machines/${id}`);
  set(data, headers.get("ETag"));
}

export function set(machine, etag) {
  Object.assign(state, {
    id: machine.id,
    etag,
    revision: machine.revision,
    definition: machine.definition,
    name: machine.name,
    dofLabels: machine.dof_labels,
  });
  for (const fn of listeners) fn(state);
}

export function clear() {
  Object.assign(state, { id: null, etag: null, revision: null, definition: null, name: "", dofLabels: [] });
  for (const fn of listeners) fn(state);
}

// Where a new measurement's data go: a new snapshot dated when measured (with its typed
// frequencies in the same request: nothing is stored if they are refused), or a chosen
// snapshot, asking before replacing data it already holds (the API answers 409 unless
// overwrite=true). Used by the New measurement wizard (measure.js).
import { api, ApiError } from "./api.js";
import { ask, h } from "./ui.js";
import { state } from "./state.js";

export const NEW = "new";

async function putMeasured(id, csv, overwrite) {
  await api(`/api/snapshots/${id}/measured${overwrite ? "?overwrite=true" : ""}`, {
    method: "PUT", headers: { "Content-Type": "text/csv" }, raw: csv });
}

// Create the snapshot the wizard's fields describe (label, date, note), with ``extra``
// fields (e.g. measured_csv); it joins the snapshot lists and is selected.
export async function newSnapshot(root, extra = {}) {
  const day = root.querySelector("#id-measured-at").value; // YYYY-MM-DD, local
  const when = day ? new Date(`${day}T12:00:00`).toISOString() : null;
  const label = root.querySelector("#id-new-label").value.trim() || `measurement ${day || "today"}`;
  const notes = root.querySelector("#id-note").value.trim();
  const { data } = await api(`/api/machines/${state.id}/snapshots`, { method: "POST",
    body: { label, taken_at: when, revision: state.revision, notes, ...extra } });
  const option = () => h("option", { value: data.id, text: `${data.label} (${new Date(data.taken_at).toLocaleDateString()})` });
  root.querySelector("#id-snapshot").append(option());
  document.getElementById("cmp-b")?.append(option()); // the Condition view's comparison
  root.querySelector("#id-snapshot").value = String(data.id);
  root.querySelector("#id-new").hidden = true;
  return String(data.id);
}

// Store typed frequencies (CSV) with the chosen or a new snapshot; its id, or null when
// the user kept the stored data. Without ``csv``: the chosen snapshot as it is.
export async function measurementFlow(root, csv) {
  const choice = root.querySelector("#id-snapshot").value;
  if (choice === NEW) {
    if (!csv) throw new Error("A new measurement needs its data: choose its files or type its frequencies.");
    const day = root.querySelector("#id-measured-at").value;
    const when = day ? new Date(`${day}T12:00:00`).toISOString() : null;
    return newSnapshot(root, { measured_at: when, measured_csv: csv });
  }
  if (!choice) throw new Error("Pick the snapshot the measurement belongs to.");
  if (csv) {
    try {
      await putMeasured(choice, csv, false);
    } catch (err) {
      if (!(err instanceof ApiError && err.status === 409)) throw err;
      const ok = await ask("Replace the measured data?",
        `${err.message.replace(/: send overwrite=true.*$/, "")}. Replace them with the data above?`, [], "Replace");
      if (!ok) return null;
      await putMeasured(choice, csv, true);
    }
  }
  return choice;
}

// "New measurement" in one flow: create the snapshot dated when measured with its data (one
// request: nothing is stored if the data are refused), or attach the data to a chosen
// snapshot, asking before replacing data it already holds (the API answers 409 unless
// overwrite=true). Returns the snapshot id to identify, or null when the user stopped.
import { api, ApiError } from "./api.js";
import { ask, h } from "./ui.js";
import { state } from "./state.js";

export const NEW = "new";

async function putMeasured(id, csv, overwrite) {
  await api(`/api/snapshots/${id}/measured${overwrite ? "?overwrite=true" : ""}`, {
    method: "PUT", headers: { "Content-Type": "text/csv" }, raw: csv });
}

export async function measurementFlow(root, csv) {
  const choice = root.querySelector("#id-snapshot").value;
  if (choice === NEW) {
    if (!csv) throw new Error("A new measurement needs its data: paste them or load a CSV file.");
    const day = root.querySelector("#id-measured-at").value; // YYYY-MM-DD, local
    const when = day ? new Date(`${day}T12:00:00`).toISOString() : null;
    const label = root.querySelector("#id-new-label").value.trim() || `measurement ${day || "today"}`;
    const { data } = await api(`/api/machines/${state.id}/snapshots`, { method: "POST",
      body: { label, taken_at: when, measured_at: when, revision: state.revision, measured_csv: csv } });
    const option = () => h("option", { value: data.id, text: `${data.label} (${new Date(data.taken_at).toLocaleDateString()})` });
    for (const id of ["#id-snapshot", "#cmp-b"]) root.querySelector(id).append(option());
    root.querySelector("#id-snapshot").value = String(data.id);
    root.querySelector("#id-new").hidden = true;
    return String(data.id);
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

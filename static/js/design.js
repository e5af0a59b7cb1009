// Isolator design in the Operating view: "Suggest isolators" asks the server for stiffness
// factors that keep the modes out of resonance, shows before and after (zones, Campbell,
// severity, sag), and "Save as a revision" saves the design with a comment.
import { ApiError, api, draw } from "./api.js";
import { fmt, guard, h, showMessage } from "./ui.js";
import { set, state } from "./state.js";
import { near, runFor } from "./notify.js";

let design = null;

// The panel's controls and (empty) result areas, for the Operating view to place.
export function designPanel() {
  design = null;
  const option = (value, text) => h("option", { value, text });
  return h("section", { id: "design", "aria-labelledby": "design-title" },
    h("h2", { id: "design-title", text: "Isolator design" }),
    h("p", {},
      h("label", { for: "design-scope", text: "Keep the margin " }),
      h("select", { id: "design-scope" }, option("nominal", "at the nominal speed"), option("range", "over the whole operating range")),
      " ", h("label", { for: "design-margin", text: " margin, % " }),
      h("input", { id: "design-margin", type: "number", min: "1", max: "99", step: "any", value: "15", size: 4 }),
      " ", h("label", { for: "design-sag", text: " sag limit, mm (blank: each element's) " }),
      h("input", { id: "design-sag", type: "number", min: "0", step: "any", size: 5 }),
      " ", h("label", { for: "design-objective", text: " with the least " }),
      h("select", { id: "design-objective" }, option("severity", "severity"), option("transmitted_force", "floor force")),
      " ", h("button", { type: "button", id: "design-run", class: "primary",
        onclick: guard((e) => runFor(e.currentTarget, ["design-result", "design-campbell"], suggest, "Suggested: before and after below.")) },
      "Suggest isolators")),
    h("p", { id: "design-verdict", role: "status" }),
    h("div", { id: "design-result" }),
    h("div", { id: "design-campbell", class: "chart" }),
    h("p", { id: "design-save-row", hidden: true },
      h("label", { for: "design-comment", text: "Comment " }),
      h("input", { id: "design-comment", size: 40, value: "suggested isolators" }),
      " ", h("button", { type: "button", id: "design-save", onclick: guard((e) => save(e.currentTarget)) }, "Save as a revision")));
}

function request() {
  const value = (id) => document.getElementById(id).value;
  const body = { scope: value("design-scope"), objective: value("design-objective"), margin: Number(value("design-margin")) / 100 };
  if (value("design-sag")) body.max_static_deflection_m = Number(value("design-sag")) / 1000;
  return body;
}

async function suggest() {
  const body = request();
  const { data } = await api(`/api/machines/${state.id}/isolator-design`, { method: "POST", body });
  design = data;
  const el = document.getElementById("design-verdict");
  el.textContent = data.verdict;
  el.className = data.feasible ? "" : "errors";
  document.getElementById("design-result").replaceChildren(table(data));
  document.getElementById("design-save-row").hidden = false;
  const { data: fig } = await api(`/api/machines/${state.id}/charts/isolator-design`, { method: "POST", body });
  await draw(document.getElementById("design-campbell"), fig);
}

// Before and after, one quantity a row.
function table(d) {
  const pc = (x) => `${fmt(100 * x, 0)} %`;
  const rows = [
    ...Object.entries(d.factors).map(([g, f]) => [`stiffness of ${g}`, "1×", `${fmt(f, 2)}×`]),
    [`resonance zones at ±${fmt(100 * d.margin, 0)} % in the range`, String(d.zones_before), String(d.zones_after)],
    ["nearest mode from an order at nominal", pc(d.nominal_margin_before), pc(d.nominal_margin)],
    ["largest severity at nominal, mm/s RMS", fmt(d.severity_before_mm_s, 2), fmt(d.severity_after_mm_s, 2)],
    ["floor force at nominal, N", fmt(d.floor_force_before_n, 1), fmt(d.floor_force_after_n, 1)],
    ["largest static sag, mm", fmt(1000 * d.static_deflection_before_m, 2), fmt(1000 * d.static_deflection_max_m, 2)],
  ];
  return h("table", { id: "design-table" },
    h("caption", { text: "Before and after the suggested factors" }),
    h("thead", {}, h("tr", {}, ["quantity", "before", "after"].map((t) => h("th", { scope: "col", text: t })))),
    h("tbody", {}, rows.map(([q, b, a]) => h("tr", {}, h("th", { scope: "row", class: "text", text: q }), h("td", { text: b }), h("td", { text: a })))));
}

// PUT the design's definition as revision n + 1 (If-Match: the revision it was made from).
async function save(button) {
  if (!design) return;
  const comment = document.getElementById("design-comment").value.trim();
  const query = comment ? `?comment=${encodeURIComponent(comment)}` : "";
  try {
    const { data, headers } = await api(`/api/machines/${state.id}${query}`, {
      method: "PUT", body: design.definition, headers: { "If-Match": state.etag },
    });
    near(button, `Saved revision ${data.revision}.`);
    showMessage(`Saved the suggested isolators as revision ${data.revision}.`);
    set(data, headers.get("ETag")); // the views render the new revision
  } catch (err) {
    if (err instanceof ApiError && err.status === 412) {
      near(button, "Not saved: the machine was saved meanwhile; suggest again on its new revision.", "error");
      return;
    }
    throw err;
  }
}

// Fleet: every machine with its status (ok | warning | alarm) and reasons, last measurement,
// worst severity zone and the worn elements of its latest identification. Sort by a column,
// filter by status or name; a machine's name opens it (its condition view) with one click.
import { getJSON } from "./api.js";
import { h } from "./ui.js";

const RANK = { ok: 0, warning: 1, alarm: 2 };
const COLUMNS = [
  { key: "name", label: "machine", value: (r) => r.name.toLowerCase() },
  { key: "status", label: "status", value: (r) => RANK[r.status] },
  { key: "last", label: "last measurement", value: (r) => r.last_measurement_at || "" },
  { key: "zone", label: "worst zone", value: (r) => r.worst_zone || "" },
  { key: "worn", label: "worn elements", value: (r) => r.worn_elements.length },
];
// the worst first: what needs attention is on top
const view = { sort: "status", descending: true, status: "all", text: "" };
let rows = [];
let root = null;

export async function show(container) {
  root = container;
  rows = await getJSON("/api/fleet");
  root.replaceChildren(
    h("h2", { text: "Fleet" }),
    h("div", { id: "fleet-tiles", class: "fleet-tiles", role: "group", "aria-label": "machines by status" }),
    h("div", { class: "fleet-filters" },
      h("label", { for: "fleet-status" }, "Status "),
      h("select", { id: "fleet-status", onchange: (e) => { view.status = e.target.value; draw(); } },
        ["all", "alarm", "warning", "ok"].map((s) =>
          h("option", { value: s, text: s, selected: s === view.status }))),
      " ",
      h("label", { for: "fleet-text" }, "Name contains "),
      h("input", { id: "fleet-text", type: "search", value: view.text,
                   oninput: (e) => { view.text = e.target.value; draw(); } })),
    h("p", { id: "fleet-count", class: "meta", "aria-live": "polite" }),
    h("table", { id: "fleet" }, h("thead"), h("tbody")),
  );
  draw();
}

function sortBy(key) {
  view.descending = view.sort === key ? !view.descending : key === "status";
  view.sort = key;
  draw();
}

function date(iso) {
  return iso ? new Date(iso).toLocaleString() : "never";
}

// Worn elements, or why there are none: never identified is not "none found".
function wornText(r) {
  if (!r.identified_at) return "not identified yet";
  return r.worn_elements.join(", ") || "none found";
}

// One tile per status with its count over the whole fleet; a tile filters by its status
// (again: all machines).
function drawTiles() {
  const pick = (s) => {
    view.status = view.status === s ? "all" : s;
    root.querySelector("#fleet-status").value = view.status;
    draw();
  };
  root.querySelector("#fleet-tiles").replaceChildren(...["alarm", "warning", "ok"].map((s) => {
    const n = rows.filter((r) => r.status === s).length;
    return h("button", { type: "button", class: `tile status-${s}`, dataset: { status: s },
                         "aria-pressed": String(view.status === s), onclick: () => pick(s) },
      h("span", { class: "tile-count", text: String(n) }), ` ${s}`);
  }));
}

function draw() {
  drawTiles();
  const col = COLUMNS.find((c) => c.key === view.sort);
  const text = view.text.trim().toLowerCase();
  const shown = rows
    .filter((r) => view.status === "all" || r.status === view.status)
    .filter((r) => !text || r.name.toLowerCase().includes(text))
    .sort((a, b) => {
      const x = col.value(a), y = col.value(b);
      const c = x < y ? -1 : x > y ? 1 : a.name.localeCompare(b.name);
      return view.descending ? -c : c;
    });
  const head = h("tr", {}, COLUMNS.map((c) => h("th", {
    class: "text",
    "aria-sort": c.key === view.sort ? (view.descending ? "descending" : "ascending") : "none",
  }, h("button", { type: "button", class: "sort", dataset: { sort: c.key }, onclick: () => sortBy(c.key) },
    c.label))), h("th", { class: "text", text: "reasons" }));
  const body = shown.map((r) => h("tr", { dataset: { machine: r.id, status: r.status } },
    h("td", { class: "text" }, h("a", { href: `/?machine=${r.id}&view=condition`, text: r.name })),
    h("td", { class: "text" }, h("span", { class: `status status-${r.status}`, text: r.status })),
    h("td", { class: "text", text: date(r.last_measurement_at) }),
    h("td", { class: "text", text: r.worst_zone || "–" }),
    h("td", { class: "text", text: wornText(r) }),
    h("td", { class: "text reasons" },
      r.reasons.length ? h("ul", {}, r.reasons.map((x) => h("li", { text: x.text }))) : "–")));
  const table = root.querySelector("#fleet");
  table.querySelector("thead").replaceChildren(head);
  table.querySelector("tbody").replaceChildren(...body);
  root.querySelector("#fleet-count").textContent =
    `${shown.length} of ${rows.length} machine${rows.length === 1 ? "" : "s"} shown`;
}

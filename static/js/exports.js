// Exports shared by the views: any table as CSV (RFC 4180 quoting, the headers with their
// units as shown), any Plotly chart as PNG or SVG.
import { h } from "./ui.js";

// One CSV field: quoted when it holds a comma, a quote, a line break or edge spaces, quotes
// doubled (RFC 4180). A text starting with = + @ or a tab is prefixed with ' so that a
// spreadsheet does not run it as a formula (a machine or snapshot name is user input).
export function csvField(value) {
  if (value === null || value === undefined) return "";
  let s = String(value);
  if (/^[=+@\t\r]/.test(s) || (/^-/.test(s) && Number.isNaN(Number(s)))) s = "'" + s;
  return /[",\r\n]|^\s|\s$/.test(s) ? `"${s.replaceAll('"', '""')}"` : s;
}

export function toCSV(header, rows) {
  return [header, ...rows].map((r) => r.map(csvField).join(",")).join("\r\n") + "\r\n";
}

// A table's CSV: the header cells' text (they hold the units), then each body row; a cell
// may carry its full-precision value in data-csv (the page shows it rounded).
export function tableCSV(table) {
  const headRow = table.querySelector("thead tr");
  const header = headRow ? [...headRow.children].map((c) => c.textContent.trim()) : [];
  const rows = [...table.querySelectorAll("tbody tr")].map((tr) => {
    const cells = [];
    for (const td of tr.children) {
      const v = td.dataset.csv ?? td.textContent.trim();
      cells.push(v);
      for (let k = 1; k < Number(td.getAttribute("colspan") || 1); k++) cells.push("");
    }
    return cells;
  });
  return toCSV(header, rows);
}

export function download(filename, text, type = "text/csv;charset=utf-8") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h("a", { href: url, download: filename, hidden: true });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

// A file name from a title: letters, digits, dashes.
export function slug(text) {
  return String(text).normalize("NFKD").replace(/[^\w.-]+/g, "-").replace(/^-+|-+$/g, "").slice(0, 80) || "export";
}

// "Download CSV" for the table with id ``tableId`` (looked up when clicked: the table may
// be re-rendered meanwhile).
export function csvButton(tableId, what, filename) {
  return h("button", { type: "button", class: "export small", dataset: { csvFor: tableId },
    "aria-label": `Download ${what} as CSV`,
    onclick: () => {
      const table = document.getElementById(tableId);
      if (table) download(`${slug(filename || what)}.csv`, tableCSV(table));
    } }, "CSV");
}

// PNG and SVG downloads of the Plotly chart with id ``chartId``.
export function chartButtons(chartId, what) {
  const one = (format) => h("button", { type: "button", class: "export small", dataset: { chartFor: chartId, format },
    "aria-label": `Download the ${what} chart as ${format.toUpperCase()}`,
    onclick: () => {
      const div = document.getElementById(chartId);
      if (!div || !div.data) return;
      Plotly.downloadImage(div, { format, filename: slug(what), width: div.clientWidth || 900,
                                  height: div.clientHeight || 500 });
    } }, format.toUpperCase());
  return h("span", { class: "exports", role: "group", "aria-label": `export the ${what} chart` }, one("png"), " ", one("svg"));
}

// A chart's <div> with its export buttons above it.
export function chartBox(chartId, what, cls = "chart") {
  return h("div", { class: "chart-box" }, h("div", { class: "chart-tools" }, chartButtons(chartId, what)),
    h("div", { id: chartId, class: cls }));
}

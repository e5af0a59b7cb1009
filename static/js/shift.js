// The modal shift between two states (snapshots or revisions): the API's MAC-paired table.
import { fmt, h } from "./ui.js";
import { annotate } from "./glossary.js";

const signed = (x, digits) => (x >= 0 ? "+" : "") + x.toFixed(digits);

export function shiftTable(pairs, id) {
  return h("table", { id }, annotate(h("thead", {}, h("tr", {},
    ["mode a → b", "MAC", "f a, Hz", "f b, Hz", "shift, Hz", "shift, %", "ζ a, %", "ζ b, %"].map((t) => h("th", { text: t })),
    h("th", { class: "text", text: "dominant DOF" }), h("th", { class: "text", text: "pairing" }))), ["MAC", "ζ"]),
    // a weak MAC (the API's uncertain flag, MAC < 0.8) is marked here as on the chart
    h("tbody", {}, pairs.map((p) => h("tr", { class: p.uncertain ? "uncertain" : null },
      h("td", { text: `${p.number} → ${p.mode_b}` }), h("td", { text: fmt(p.mac) }),
      h("td", { text: fmt(p.frequency_a_hz) }), h("td", { text: fmt(p.frequency_b_hz) }),
      h("td", { text: signed(p.shift_hz, 3) }), h("td", { text: signed(p.shift_percent, 2) }),
      h("td", { text: p.damping_ratio_a === null ? "" : fmt(p.damping_ratio_a * 100, 2) }),
      h("td", { text: p.damping_ratio_b === null ? "" : fmt(p.damping_ratio_b * 100, 2) }),
      h("td", { class: "text", text: p.dominant_dof_a }),
      h("td", { class: "text pairing", text: p.uncertain ? "uncertain (weak MAC)" : "sure" })))));
}

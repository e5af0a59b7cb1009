// A verdict in three parts: the sentence, what to do, and the numbers behind it one click
// away (a <details>). The sentence and the action come from the server (app/dynamics/verdicts.py).
import { h } from "./ui.js";
import { annotate } from "./glossary.js";

// ``v``: {verdict, action}; ``numbers``: nodes shown when "The numbers behind it" is opened.
export function verdictBlock(id, v, numbers = [], tone = "") {
  const box = h("div", { id, class: `verdict ${tone}`.trim() },
    h("p", { class: "verdict-text", id: `${id}-text`, text: v.verdict }),
    h("p", { class: "verdict-action", id: `${id}-action` }, h("strong", { text: "What to do: " }), v.action || "—"),
    h("details", { class: "verdict-numbers", id: `${id}-numbers` },
      h("summary", { text: "The numbers behind it" }), ...[numbers].flat()));
  return annotate(box);
}

// A small table of label → value rows, for the numbers behind a verdict.
export function numbersTable(rows) {
  return h("table", { class: "numbers" }, h("tbody", {},
    rows.map(([label, value]) => h("tr", {}, h("th", { class: "text", scope: "row", text: label }), h("td", { text: value })))));
}

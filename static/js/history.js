// History: the revisions of the machine with their comments; view one, compare any two
// (the fields changed, old → new, and the modal shift), or restore one as a new revision.
import { api, getJSON } from "./api.js";
import { guard, h, showMessage } from "./ui.js";
import { state, set } from "./state.js";
import { confirmDiscard } from "./editor.js";
import { shiftTable } from "./shift.js";

let root = null;

export async function show(container) {
  root = container;
  const revisions = await getJSON(`/api/machines/${state.id}/revisions`);
  const newest = revisions.length ? revisions[revisions.length - 1].revision : null;
  const pick = (side, r, checked) => h("input", { type: "radio", name: `diff-${side}`, value: r.revision, checked,
    "aria-label": `compare revision ${r.revision} as ${side}` });
  const row = (r) => h("tr", { dataset: { revision: r.revision } },
    h("td", { text: r.revision + (r.revision === state.revision ? " (current)" : "") }),
    h("td", { class: "text", text: new Date(r.created_at).toLocaleString() }),
    h("td", { class: "text", text: r.name }),
    h("td", { class: "text by", text: r.created_by || "" }),
    h("td", { class: "text comment", text: r.comment }),
    h("td", { class: "text", text: r.content_hash.slice(0, 12) }),
    h("td", {}, pick("a", r, r.revision === newest - 1)), h("td", {}, pick("b", r, r.revision === newest)),
    h("td", {},
      h("button", { type: "button", onclick: guard(() => view(r.revision)) }, "View"), " ",
      r.revision === state.revision
        ? null
        : h("button", { type: "button", onclick: guard(() => restore(r.revision)) }, "Restore")));
  const head = h("tr", {}, h("th", { text: "revision" }), h("th", { class: "text", text: "saved" }),
    h("th", { class: "text", text: "name" }), h("th", { class: "text", text: "saved by" }),
    h("th", { class: "text", text: "comment" }),
    h("th", { class: "text", text: "content hash" }), h("th", { text: "a" }), h("th", { text: "b" }), h("th"));
  root.replaceChildren(
    h("table", { id: "revisions" }, h("thead", {}, head), h("tbody", {}, revisions.slice().reverse().map(row))),
    h("p", {}, h("button", { type: "button", id: "diff-run", onclick: guard(diff) }, "Compare revisions a → b")),
    h("div", { id: "revision-diff" }),
    h("div", { id: "revision-detail" }),
  );
}

async function view(n) {
  const r = await getJSON(`/api/machines/${state.id}/revisions/${n}`);
  root.querySelector("#revision-detail").replaceChildren(h("h2", { text: `Revision ${n}` }),
    r.comment ? h("p", { text: `Comment: ${r.comment}` }) : null,
    h("pre", { class: "definition", text: JSON.stringify(r.definition, null, 2) }));
}

async function diff() {
  const a = root.querySelector("input[name=diff-a]:checked")?.value;
  const b = root.querySelector("input[name=diff-b]:checked")?.value;
  if (!a || !b) throw new Error("Pick a revision a and a revision b to compare.");
  const d = await getJSON(`/api/machines/${state.id}/revisions/${a}/diff/${b}`);
  const side = (s) => `revision ${s.revision}${s.comment ? ` (“${s.comment}”)` : ""}`;
  const shift = d.modal_shift
    ? [h("h3", { text: "Modal shift (modes paired by MAC)" }), shiftTable(d.modal_shift.pairs, "diff-shift")]
    : [h("p", { id: "diff-shift-note", text: `No modal shift: ${d.modal_shift_note}.` })];
  root.querySelector("#revision-diff").replaceChildren(
    h("h2", { text: `${side(d.a)} → ${side(d.b)}` }),
    d.changes.length
      ? h("ul", { id: "diff-changes" }, d.changes.map((c) => h("li", { dataset: { path: c.path, kind: c.kind }, text: c.text })))
      : h("p", { id: "diff-changes", text: "No field changed." }),
    ...shift);
}

async function restore(n) {
  if (!confirmDiscard("restore a revision")) return;
  const r = await getJSON(`/api/machines/${state.id}/revisions/${n}`);
  const comment = encodeURIComponent(`restored revision ${n}`);
  const { data, headers } = await api(`/api/machines/${state.id}?comment=${comment}`, {
    method: "PUT", body: r.definition, headers: { "If-Match": state.etag },
  });
  set(data, headers.get("ETag"));
  showMessage(`Restored revision ${n} as revision ${data.revision}.`);
}

// History: the revisions of the machine; view one, or restore it as a new revision.
import { api, getJSON } from "./api.js";
import { guard, h, showMessage } from "./ui.js";
import { state, set } from "./state.js";

let root = null;

export async function show(container) {
  root = container;
  const revisions = await getJSON(`/api/machines/${state.id}/revisions`);
  const row = (r) => h("tr", {},
    h("td", { text: r.revision + (r.revision === state.revision ? " (current)" : "") }),
    h("td", { class: "text", text: new Date(r.created_at).toLocaleString() }),
    h("td", { class: "text", text: r.name }),
    h("td", { class: "text by", text: r.created_by || "" }),
    h("td", { class: "text", text: r.content_hash.slice(0, 12) }),
    h("td", {},
      h("button", { type: "button", onclick: guard(() => view(r.revision)) }, "View"), " ",
      r.revision === state.revision
        ? null
        : h("button", { type: "button", onclick: guard(() => restore(r.revision)) }, "Restore")));
  const head = h("tr", {}, h("th", { text: "revision" }), h("th", { class: "text", text: "saved" }),
    h("th", { class: "text", text: "name" }), h("th", { class: "text", text: "saved by" }),
    h("th", { class: "text", text: "content hash" }), h("th"));
  root.replaceChildren(
    h("table", { id: "revisions" }, h("thead", {}, head), h("tbody", {}, revisions.slice().reverse().map(row))),
    h("div", { id: "revision-detail" }),
  );
}

async function view(n) {
  const r = await getJSON(`/api/machines/${state.id}/revisions/${n}`);
  root.querySelector("#revision-detail").replaceChildren(h("h2", { text: `Revision ${n}` }),
    h("pre", { class: "definition", text: JSON.stringify(r.definition, null, 2) }));
}

async function restore(n) {
  const r = await getJSON(`/api/machines/${state.id}/revisions/${n}`);
  const { data, headers } = await api(`/api/machines/${state.id}`, {
    method: "PUT", body: r.definition, headers: { "If-Match": state.etag },
  });
  set(data, headers.get("ETag"));
  showMessage(`Restored revision ${n} as revision ${data.revision}.`);
}

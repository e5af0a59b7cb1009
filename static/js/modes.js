// Modes: table (undamped, damped, paper's method and the difference), frequency chart,
// animated 3D mode shape with play/pause and amplitude scale, energy by body.
import { api, plot } from "./api.js";
import { fmt, guard, h } from "./ui.js";
import { state } from "./state.js";
import { annotate } from "./glossary.js";
import { chartBox, csvButton } from "./exports.js";

let root = null;
let renderedFor = null;

export async function show(container) {
  root = container;
  const key = `${state.id}:${state.revision}`;
  if (renderedFor === key) return;
  renderedFor = key;
  playing = false; // the old chart goes with the old render
  root.replaceChildren(
    h("p", {},
      h("label", { for: "method", text: "Damped modes by " }),
      h("select", { id: "method", onchange: guard(() => drawFrequencies()) },
        h("option", { value: "exact", text: "exact (state space)" }),
        h("option", { value: "paper", text: "the paper's method (eqs. 15–17)" }))),
    h("div", { id: "modes-summary", role: "status" }),
    h("p", { class: "chart-tools" }, csvButton("modes-table", "the modes table", `modes ${state.definition?.name || state.id}`)),
    h("table", { id: "modes-table" }, annotate(h("thead", {}, h("tr", {},
      ["mode", "f, Hz (undamped)", "f_n, Hz (damped)", "f_d, Hz", "ζ, %", "t(1 %), s", "ζ paper, %", "Δζ paper − exact, %"]
        .map((t) => h("th", { text: t })), h("th", { class: "text", text: "dominant DOF" }))), ["ζ"]), h("tbody")),
    chartBox("frequency-chart", "natural frequencies"),
    h("h2", { text: "Mode shape" }),
    h("p", {},
      h("label", { for: "mode-index", text: "Mode " }), h("select", { id: "mode-index", onchange: guard(() => drawMode()) }),
      " ", h("label", { for: "mode-scale", text: "amplitude scale (blank: auto) " }),
      h("input", { id: "mode-scale", type: "number", min: "0", step: "any", onchange: guard(() => drawMode()) }),
      " ", h("button", { type: "button", id: "mode-play", onclick: guard(() => play()) }, "▶ Play"),
      " ", h("button", { type: "button", id: "mode-pause", onclick: guard(() => pause()) }, "❚❚ Pause")),
    h("div", { class: "row" },
      chartBox("mode-chart", "mode shape", "chart tall"),
      chartBox("energy-chart", "kinetic energy by body", "chart short")),
  );
  try {
    const body = { method: "exact" };
    const [exact, paper] = await Promise.all([
      api(`/api/machines/${state.id}/modal`, { method: "POST", body }),
      api(`/api/machines/${state.id}/modal`, { method: "POST", body: { method: "paper" } }),
    ]);
    fillTable(exact.data, paper.data);
    await Promise.all([drawFrequencies(), drawMode()]);
  } catch (err) {
    renderedFor = null; // not shown: the next visit renders again
    throw err;
  }
}

function fillTable(exact, paper) {
  const elastic = exact.modes.filter((m) => !m.rigid_body);
  // one mode number: each damped root carries the number of the undamped mode it belongs to
  const byNumber = (list) => new Map(list.map((d) => [d.number, d]));
  const exactDamped = byNumber(exact.damped_modes);
  const paperDamped = byNumber(paper.damped_modes);
  const rows = exact.modes.map((m) => {
    if (m.rigid_body) {
      return h("tr", { class: "rigid", "data-mode": m.number }, h("td", { text: m.number }), annotate(h("td", { text: "0 (rigid-body mode)" }), ["rigid-body mode"]),
        h("td", { colspan: 6, class: "text", text: `free motion: ${m.free_motion || "no stiffness resists it"}` }),
        h("td", { class: "text", text: m.dominant_dof }));
    }
    const d = exactDamped.get(m.number);
    const p = paperDamped.get(m.number);
    const dz = d && p ? (p.damping_ratio - d.damping_ratio) * 100 : null;
    return h("tr", { "data-mode": m.number }, h("td", { text: m.number }), h("td", { text: fmt(m.frequency_hz) }),
      h("td", { text: d ? fmt(d.natural_frequency_hz) : "" }), h("td", { text: d ? fmt(d.damped_frequency_hz) : "" }),
      h("td", { text: d ? fmt(d.damping_ratio * 100, 2) : "" }), h("td", { text: d ? fmt(d.settling_time_s) : "" }),
      h("td", { text: p ? fmt(p.damping_ratio * 100, 2) : "" }), h("td", { text: dz === null ? "" : (dz >= 0 ? "+" : "") + dz.toFixed(3) }),
      h("td", { class: "text", text: m.dominant_dof }));
  });
  root.querySelector("#modes-table tbody").replaceChildren(...rows);
  const slow = exact.damped_modes.filter((d) => d.settling_time_s === null || d.settling_time_s > 1).length;
  root.querySelector("#modes-summary").textContent =
    `${exact.modes.length} modes: ${elastic.length} with non-zero frequency, ${exact.rigid_body_modes} rigid-body; ` +
    `lowest ${fmt(elastic[0]?.frequency_hz, 2)} Hz; ${slow} mode(s) take longer than 1 s to settle to 1 %.`;
  const select = root.querySelector("#mode-index");
  select.replaceChildren(...exact.modes.map((m) => h("option", { value: m.number,
    text: `${m.number}: ${m.rigid_body ? "rigid-body" : fmt(m.frequency_hz, 2) + " Hz"} (${m.dominant_dof})` })));
  select.value = String((elastic[0] || exact.modes[0]).number);
}

async function drawFrequencies() {
  const method = root.querySelector("#method").value;
  await plot("frequency-chart", `/api/machines/${state.id}/charts/frequencies?method=${method}`);
}

async function drawMode() {
  const index = root.querySelector("#mode-index").value;
  const scale = root.querySelector("#mode-scale").value;
  const q = new URLSearchParams({ index, frames: "24" });
  if (scale) q.set("scale", scale);
  const wasPlaying = playing;
  if (playing) pause();
  await Promise.all([
    plot("mode-chart", `/api/machines/${state.id}/charts/mode?${q}`),
    plot("energy-chart", `/api/machines/${state.id}/charts/energy?index=${index}`),
  ]);
  if (wasPlaying) play();
}

// Plotly rejects the promise of an animation that a later one interrupts: that is expected.
const interrupted = () => {};
let playing = false;

// One pass over the frames, then the next, until paused; each frame shown counts in
// data-frame (the browser tests read it).
function loop(div) {
  if (!playing) return;
  Plotly.animate(div, null, { frame: { duration: 60, redraw: true }, transition: { duration: 0 }, mode: "immediate" })
    .then(() => loop(div), interrupted);
}

function counted(div) {
  if (div.dataset.counting) return;
  div.dataset.counting = "true";
  div.dataset.frame = "0";
  div.on("plotly_animatingframe", () => { div.dataset.frame = String(Number(div.dataset.frame) + 1); });
}

function play() {
  const div = root.querySelector("#mode-chart");
  if (!div._transitionData || !(div._transitionData._frames || []).length) return;
  counted(div);
  div.dataset.playing = "true";
  if (playing) return;
  playing = true;
  loop(div);
}

function pause() {
  playing = false;
  const div = root.querySelector("#mode-chart");
  Plotly.animate(div, [null], { mode: "immediate", frame: { duration: 0 }, transition: { duration: 0 } })
    .catch(interrupted);
  div.dataset.playing = "false";
}

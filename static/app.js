// Small viewer over the REST API: machines, frequencies, mode shapes (Plotly, served locally).
const $ = (id) => document.getElementById(id);

async function api(path, options = {}) {
  const res = await fetch(path, { headers: { "Content-Type": "application/json" }, ...options });
  const body = await res.json();
  if (!res.ok) throw new Error(body.message || res.statusText);
  return body;
}

function status(text, error = false) {
  $("status").textContent = text;
  $("status").className = error ? "error" : "";
}

async function plot(div, path) {
  const fig = await api(path);
  Plotly.react(div, fig.data, fig.layout, { responsive: true });
}

async function showMachine() {
  const id = $("machine").value;
  const method = $("method").value;
  if (!id) return;
  status("computing…");
  try {
    const modal = await api(`/api/machines/${id}/modal`, {
      method: "POST", body: JSON.stringify({ method }),
    });
    const modeSel = $("mode");
    const keep = modeSel.value;
    modeSel.innerHTML = "";
    for (const m of modal.modes) {
      const o = document.createElement("option");
      o.value = m.index;
      o.textContent = `${m.index}: ${m.rigid_body ? "rigid" : m.frequency_hz.toFixed(2) + " Hz"}`;
      modeSel.append(o);
    }
    const firstElastic = modal.modes.find((m) => !m.rigid_body);
    modeSel.value = keep && modal.modes[keep - 1] ? keep : (firstElastic || modal.modes[0]).index;
    const rows = modal.damped_modes.map((d, i) => {
      const m = modal.modes.filter((x) => !x.rigid_body)[i];
      const t = d.settling_time_s === null ? "∞" : d.settling_time_s.toFixed(3);
      return `<tr><td>${d.index}</td><td>${m ? m.frequency_hz.toFixed(3) : ""}</td>
        <td>${d.natural_frequency_hz.toFixed(3)}</td><td>${(d.damping_ratio * 100).toFixed(2)}</td>
        <td>${t}</td><td>${d.dominant_dof}</td></tr>`;
    });
    $("modes").tBodies[0].innerHTML = rows.join("");
    await Promise.all([
      plot("frequencies", `/api/machines/${id}/charts/frequencies?method=${method}`),
      showMode(),
    ]);
    status(`${modal.modes.length} modes, ${modal.rigid_body_modes} rigid-body`);
  } catch (err) {
    status(err.message, true);
  }
}

async function showMode() {
  const id = $("machine").value;
  await plot("shape", `/api/machines/${id}/charts/mode?index=${$("mode").value}&method=${$("method").value}`);
}

async function init() {
  try {
    const machines = await api("/api/machines");
    for (const m of machines) {
      const o = document.createElement("option");
      o.value = m.id;
      o.textContent = `${m.name} (rev. ${m.revision})`;
      $("machine").append(o);
    }
    if (!machines.length) status("no machines stored yet");
    $("machine").addEventListener("change", showMachine);
    $("method").addEventListener("change", showMachine);
    $("mode").addEventListener("change", () => showMode().catch((e) => status(e.message, true)));
    await showMachine();
  } catch (err) {
    status(err.message, true);
  }
}

init();

// Fetch wrapper: JSON in and out, a visible "working" indicator, errors as ApiError; an
// analysis taken as a job (202) is followed to its result (jobs.js).
import { followJob } from "./jobs.js";
import { serverUnreachable, whenOnline } from "./notify.js";

const busyEl = () => document.getElementById("busy");
let pending = 0;

function busy(delta) {
  pending += delta;
  busyEl().hidden = pending === 0;
  document.body.setAttribute("aria-busy", pending > 0 ? "true" : "false");
}

export class ApiError extends Error {
  constructor(status, body) {
    super((body && body.message) || `HTTP ${status}`);
    this.status = status;
    this.body = body || {};
    this.detail = (body && body.detail) || [];
  }
}

// the session's CSRF token: the non-HttpOnly cookie set at sign-in, echoed in a header on
// every state-changing request (a cross-site page can read neither)
export function csrfToken() {
  const m = document.cookie.match(/(?:^|;\s*)mv_csrf=([^;]*)/);
  return m ? decodeURIComponent(m[1]) : "";
}

const SAFE = new Set(["GET", "HEAD", "OPTIONS"]);
// analyses and the body helpers store nothing, so a request the network lost may be sent again
const ANALYSIS = /\/(modal|response|harmonic|frf|unbalance|resonance-zones|campbell|static|transmitted)$|\/charts\/|^\/api\/(analysis|bodies)\//;

// A request that never reached the server (fetch rejects with a TypeError) waits until the
// server answers again and is sent once more, if it is safe to repeat; otherwise it fails
// with that network error (the caller says that nothing was saved).
export async function api(path, options = {}) {
  const method = (options.method || "GET").toUpperCase();
  const repeatable = SAFE.has(method) || ANALYSIS.test(path.split("?")[0]);
  for (;;) {
    try {
      return await attempt(path, options);
    } catch (err) {
      if (!(err instanceof TypeError)) throw err;
      serverUnreachable();
      if (!repeatable) throw Object.assign(err, { notRepeated: true }); // a write: not sent again
      await whenOnline();
    }
  }
}

// ``job``: where to show a job's progress and Cancel (see followJob), when it becomes one.
async function attempt(path, { method = "GET", body, headers = {}, raw, job: view } = {}) {
  busy(+1);
  try {
    const init = { method, headers: { ...headers }, credentials: "same-origin" };
    if (!SAFE.has(method.toUpperCase())) init.headers["X-CSRF-Token"] = csrfToken();
    if (raw !== undefined) {
      init.body = raw; // sent as is, with the caller's Content-Type
    } else if (body !== undefined) {
      init.headers["Content-Type"] = "application/json";
      init.body = JSON.stringify(body);
    }
    const res = await fetch(path, init);
    const text = await res.text();
    let data = null;
    try {
      data = text ? JSON.parse(text) : null;
    } catch {
      data = { message: `HTTP ${res.status}: the server's answer was not JSON` };
    }
    if (res.status === 401) window.location.assign("/login"); // not signed in, or the session ended
    if (!res.ok) throw new ApiError(res.status, data);
    const job = res.headers.get("Location");
    if (res.status === 202 && job && job.startsWith("/api/jobs/")) return await followJob(job, data, api, ApiError, view);
    return { data, headers: res.headers };
  } finally {
    busy(-1);
  }
}

export async function getJSON(path) {
  return (await api(path)).data;
}

// Break a chart title into lines that fit the chart's width, so narrow screens do not clip
// it; the top margin grows by the added lines.
function fitTitle(layout, width) {
  const title = typeof layout.title === "string" ? { text: layout.title } : layout.title;
  if (!title || !title.text || !width) return layout;
  const size = (title.font && title.font.size) || 17;
  const perLine = Math.max(16, Math.floor((width - 40) / (0.56 * size)));
  const lines = [];
  for (const part of title.text.split("<br>")) {
    let line = "";
    for (const word of part.split(" ")) {
      if (line && (line + " " + word).replace(/<[^>]+>/g, "").length > perLine) {
        lines.push(line);
        line = word;
      } else {
        line = line ? `${line} ${word}` : word;
      }
    }
    lines.push(line);
  }
  const extra = lines.length - title.text.split("<br>").length;
  const margin = { ...(layout.margin || {}) };
  if (extra > 0) margin.t = (margin.t ?? 80) + Math.ceil(extra * 1.3 * size);
  return { ...layout, margin, title: { ...title, text: lines.join("<br>") } };
}

// plotly.js, loaded once, when the first chart is drawn: the views (the fleet first) paint
// before it. Its versioned URL is the page's <meta name="plotly-src">.
let plotlyLoading = null;
export function loadPlotly() {
  if (window.Plotly) return Promise.resolve(window.Plotly);
  if (!plotlyLoading) {
    busy(+1);
    plotlyLoading = new Promise((resolve, reject) => {
      const script = document.createElement("script");
      script.src = document.querySelector("meta[name=plotly-src]").content;
      script.onload = () => resolve(window.Plotly);
      script.onerror = () => {
        plotlyLoading = null; // a later chart tries again
        reject(new Error("the chart library could not be loaded: check the connection and reload"));
      };
      document.head.append(script);
    }).finally(() => busy(-1));
  }
  return plotlyLoading;
}

// Draw a Plotly figure {data, layout, frames?} into the element with id ``div``.
export async function draw(div, fig) {
  const Plotly = await loadPlotly();
  const width = document.getElementById(div)?.clientWidth;
  await Plotly.react(div, fig.data, fitTitle(fig.layout || {}, width), { responsive: true, displaylogo: false,
    // every chart: PNG from Plotly's camera button, SVG from this one
    modeBarButtonsToAdd: [{ name: "Download plot as SVG", icon: Plotly.Icons.disk,
      click: (gd) => Plotly.downloadImage(gd, { format: "svg", filename: "chart" }) }] });
  if (fig.frames && fig.frames.length) await Plotly.addFrames(div, fig.frames);
  return fig;
}

export async function plot(div, path) {
  return draw(div, await getJSON(path));
}

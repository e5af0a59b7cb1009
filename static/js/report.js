// The printable report: draws the charts its page names (data-chart: a GET of the API;
// data-chart-post with data-body: a POST), static (no hover tools), then marks the page
// ready; the Print button opens the browser's print dialog (Save as PDF).
import { csrfToken } from "./api.js";

async function figure(el) {
  const post = el.dataset.chartPost;
  const res = await fetch(post || el.dataset.chart, post
    ? { method: "POST", credentials: "same-origin", body: el.dataset.body || "{}",
        headers: { "Content-Type": "application/json", "X-CSRF-Token": csrfToken() } }
    : { credentials: "same-origin" });
  if (!res.ok) throw new Error(`chart ${res.status}`);
  return res.json();
}

async function draw(el) {
  try {
    const fig = await figure(el);
    const layout = { ...fig.layout, width: 900, height: 420, updatemenus: [] };
    await Plotly.newPlot(el, fig.data, layout, { staticPlot: true, displaylogo: false });
    el.dataset.state = "drawn";
  } catch (err) {
    el.replaceChildren(document.createTextNode(`This chart could not be drawn (${err.message}).`));
    el.dataset.state = "failed";
  }
}

document.getElementById("print")?.addEventListener("click", () => window.print());
await Promise.all([...document.querySelectorAll("[data-chart], [data-chart-post]")].map(draw));
document.body.dataset.state = "ready";

// Long analyses as jobs. An analysis that answers 202 Accepted (Location: /api/jobs/{id})
// is followed here: a progress bar with the job's message and a Cancel button, polled
// until the job ends; its result then stands in for the synchronous answer. A failed or
// cancelled job ends in an error with a plain message: there is no spinner without an end.
const POLL_MS = 400;
const FINAL = new Set(["done", "failed", "cancelled"]);

function el(tag, attrs = {}, text = "") {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}

// the list of running jobs, under the header (created on first use)
function list() {
  let box = document.getElementById("jobs");
  if (!box) {
    box = el("div", { id: "jobs", class: "jobs", "aria-live": "polite" });
    const main = document.getElementById("content");
    main ? main.before(box) : document.body.append(box);
  }
  return box;
}

function row(job) {
  const bar = el("progress", { class: "job-progress", max: "1", value: String(job.progress),
                               "aria-label": `${job.kind} progress` });
  const message = el("span", { class: "job-message" }, job.message);
  const cancel = el("button", { type: "button", class: "job-cancel" }, "Cancel");
  const item = el("div", { class: "job", "data-job": job.id, role: "group",
                           "aria-label": `${job.kind} analysis running as a job` });
  item.append(el("span", { class: "job-kind" }, `${job.kind}: `), bar, " ", message, " ", cancel);
  list().append(item);
  return { item, bar, message, cancel };
}

const delay = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// Follow the job at `location` (its first state `first`) to its end; `request(path, opts)`
// is api() and `ApiError` its error class (passed in: this module does not import api.js).
// `view` ({bar, message, cancel} elements of the caller's own) shows the job where the
// user started it instead of in the list under the header; the caller shows and hides it.
export async function followJob(location, first, request, ApiError, view = null) {
  const ui = view ? { ...view, item: null } : row(first);
  let cancelling = false;
  const cancel = async () => {
    cancelling = true;
    ui.cancel.disabled = true;
    ui.message.textContent = "cancelling…";
    await request(location, { method: "DELETE" });
  };
  ui.cancel.disabled = false;
  ui.cancel.addEventListener("click", cancel);
  try {
    let job = first;
    while (!FINAL.has(job.state)) {
      ui.bar.value = job.progress;
      if (!cancelling) ui.message.textContent = job.message;
      await delay(POLL_MS);
      job = (await request(location)).data;
    }
    if (job.state === "done") return await request(job.result_url);
    const text = job.state === "cancelled"
      ? `The ${job.kind} analysis was cancelled.`
      : `The ${job.kind} analysis failed: ${job.error || "no reason given"}.`;
    throw new ApiError(job.state === "cancelled" ? 499 : 500, { error: job.state, message: text });
  } finally {
    ui.cancel.removeEventListener("click", cancel);
    ui.cancel.disabled = true;
    ui.item?.remove();
  }
}

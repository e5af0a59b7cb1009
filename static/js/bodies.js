// The editor's body helpers: a body's mass and inertia from a uniform solid (box or
// cylinder), and the attachment points of its elements from its size (the corners of its
// bottom or top face). The numbers come from the core through POST /api/bodies/inertia and
// /api/bodies/mount-points: one implementation, the server's.
import { api } from "./api.js";
import { ask, guard, h, showMessage } from "./ui.js";

// body → the solid last given to its helpers (pre-fills the next dialog; not saved)
const solids = new WeakMap();

// The two buttons beside a body's mass. ctx: { elements(): the draft's elements,
// selected(): the selected element rows, rerender(listKey), fail(path, rule): a refusal
// shown at that field }.
export function bodyHelpers(body, i, ctx) {
  const n = i + 1;
  return [
    h("button", { type: "button", class: "small", "aria-label": `body ${n} mass and inertia from a shape…`,
      title: "mass and inertia of a uniform solid box or cylinder", onclick: guard(() => fromShape(body, ctx)) }, "shape…"),
    h("button", { type: "button", class: "small", "aria-label": `body ${n} mounts…: attachment points from its size`,
      title: "the attachment points of its elements at the corners of its bottom or top face",
      onclick: guard(() => mountPoints(body, i, ctx)) }, "mounts…"),
  ];
}

const number = (name, label, value) => ({ name, label, value: value ?? "", type: "number" });
// a dialog's number field as JSON: an empty or non-numeric field is sent as null, refused by name
const value = (text) => (String(text).trim() === "" || !Number.isFinite(Number(text)) ? null : Number(text));

async function fromShape(body, ctx) {
  const last = solids.get(body) || {};
  const kind = await ask("Mass and inertia from a shape",
    `Body '${body.name}' as a uniform solid, its axes along the solid's; its position stays.`, [
      { name: "shape", label: "Shape", value: last.shape, options: [
        { value: "box", label: "box" }, { value: "cylinder", label: "cylinder" }] },
      number("mass", "Mass, kg", body.mass),
    ], "Next");
  if (!kind) return;
  const fields = kind.shape === "box"
    ? [number("a", "a, edge along x, m", last.a), number("b", "b, edge along y, m", last.b), number("c", "c, edge along z, m", last.c)]
    : [number("radius", "Radius, m", last.radius), number("length", "Length, m", last.length),
       { name: "axis", label: "Axis along", value: last.axis ?? "z", options: ["x", "y", "z"].map((a) => ({ value: a, label: a })) }];
  const dims = await ask(`Mass and inertia of a ${kind.shape}`,
    kind.shape === "box" ? "Principal moments m(b²+c²)/12, m(a²+c²)/12, m(a²+b²)/12."
      : "Principal moments m r²/2 about its axis, m(3r²+L²)/12 across.", fields, "Set mass and inertia");
  if (!dims) return;
  const request = { shape: kind.shape, mass: value(kind.mass) };
  for (const f of fields) request[f.name] = f.name === "axis" ? dims.axis : value(dims[f.name]);
  const { data } = await api("/api/bodies/inertia", { method: "POST", body: request });
  solids.set(body, request);
  body.mass = data.mass;
  body.inertia = data.inertia;
  ctx.rerender("bodies");
  const m = data.principal_moments.map((x) => x.toPrecision(4)).join(", ");
  showMessage(`Body '${body.name}': ${data.mass} kg, principal moments ${m} kg·m² from a ${kind.shape} (not saved yet).`);
}

// The body's ends of its elements, the selected elements first: [{ element, key }].
function attachments(body, ctx) {
  const ends = ctx.elements().flatMap((e, k) => [["body_a", "point_a"], ["body_b", "point_b"]]
    .filter(([b]) => e[b] === body.name).map(([, key]) => ({ element: e, key, k })));
  const picked = ends.filter((x) => ctx.selected().has(x.k));
  return (picked.length ? picked : ends).slice(0, 4);
}

async function mountPoints(body, i, ctx) {
  const ends = attachments(body, ctx);
  if (!ends.length) return ctx.fail(`bodies[${i}].mass`, "mount points: no element attaches to this body; add its elements first");
  const last = solids.get(body) || {};
  const names = ends.map((x) => x.element.name).join(", ");
  const answer = await ask("Mount points from size",
    `The corners of body '${body.name}' as a box, for ${names} (the selected elements, else the first four on it).`, [
      number("a", "a, edge along x, m", last.a), number("b", "b, edge along y, m", last.b),
      number("c", "c, edge along z, m", last.c), number("inset", "Inset from the edges, m", "0"),
      { name: "face", label: "Face", options: [{ value: "bottom", label: "bottom" }, { value: "top", label: "top" }] },
    ], "Set points");
  if (!answer) return;
  const request = { a: value(answer.a), b: value(answer.b), c: value(answer.c), inset: value(answer.inset), face: answer.face };
  const { data } = await api("/api/bodies/mount-points", { method: "POST", body: request });
  ends.forEach((x, j) => { x.element[x.key] = data.points[j]; });
  ctx.rerender("elements");
  showMessage(`Set the points on '${body.name}' of ${names} to its ${answer.face} corners (not saved yet).`);
}

// One glossary for the technical terms: a short explanation on hover or keyboard focus.
// term("MAC") gives a focusable span described (aria-describedby) by the term's tooltip, a
// single role="tooltip" element per term, shown beside whichever use has the pointer or focus.

export const GLOSSARY = {
  "MAC": "Modal Assurance Criterion: how alike two mode shapes are, from 0 (unrelated) to 1 " +
    "(the same shape). Below 0.8 two modes are not surely the same mode.",
  "ζ": "Damping ratio: the share of critical damping. A vibration in a mode with ζ = 2 % " +
    "dies down to 1 % of its size in about 37 cycles.",
  "half-power band": "The frequencies around a natural frequency f_n where the response is at " +
    "least 1/√2 of its peak: f_n(1 ± ζ). An excitation inside it resonates.",
  "confounded": "Two parts whose changes these measurements cannot tell apart: a softer one " +
    "and a stiffer other fit the data equally well. Measuring more modes separates them.",
  "whirl": "The way a spinning rotor's centre orbits: forward whirl turns with the rotation, " +
    "backward whirl against it. Gyroscopic effects split a mode into the two.",
  "rigid-body mode": "A motion with no stiffness against it (the machine moves as a whole, " +
    "e.g. free rotation of a spindle): natural frequency 0, not a vibration.",
  "severity zone": "ISO 10816 classes of vibration velocity (mm/s RMS): A new machine, " +
    "B acceptable long-term, C not acceptable long-term, D severe enough to cause damage.",
  "resonance zone": "The speeds at which an excitation (a rotor's once-per-revolution " +
    "unbalance, or a cutter's knives) falls inside a mode's half-power band.",
};

const slug = (name) => `gloss-${[...name].map((c) => (/[a-z0-9]/i.test(c) ? c.toLowerCase() : c.codePointAt(0))).join("")}`;

function tooltip(name) {
  const id = slug(name);
  let tip = document.getElementById(id);
  if (!tip) {
    tip = document.createElement("span");
    tip.id = id;
    tip.className = "tooltip";
    tip.setAttribute("role", "tooltip");
    tip.textContent = `${name}: ${GLOSSARY[name]}`;
    tip.hidden = true;
    document.body.append(tip);
  }
  return tip;
}

function show(el, tip) {
  for (const other of document.querySelectorAll(".tooltip:not([hidden])")) other.hidden = true;
  tip.hidden = false;
  const r = el.getBoundingClientRect();
  const width = Math.min(320, window.innerWidth - 16);
  tip.style.maxWidth = `${width}px`;
  tip.style.left = `${Math.max(8, Math.min(r.left + window.scrollX, window.scrollX + window.innerWidth - width - 8))}px`;
  tip.style.top = `${r.bottom + window.scrollY + 4}px`;
  el.dataset.tip = "open";
}

function hide(el, tip) {
  tip.hidden = true;
  delete el.dataset.tip;
}

// A use of a glossary term: ``text`` shown (default the term), the explanation on hover/focus.
export function term(name, text = name) {
  if (!GLOSSARY[name]) throw new Error(`no glossary entry for ${name}`);
  const tip = tooltip(name);
  const el = document.createElement("span");
  el.className = "term";
  el.tabIndex = 0;
  el.textContent = text;
  el.dataset.term = name;
  el.setAttribute("aria-describedby", tip.id);
  el.addEventListener("mouseenter", () => show(el, tip));
  el.addEventListener("focus", () => show(el, tip));
  el.addEventListener("mouseleave", () => { if (document.activeElement !== el) hide(el, tip); });
  el.addEventListener("blur", () => hide(el, tip));
  el.addEventListener("keydown", (e) => { if (e.key === "Escape") hide(el, tip); });
  return el;
}

// Wrap the first use of each glossary term in ``root``'s text (verdicts, captions) in term().
export function annotate(root, names = Object.keys(GLOSSARY)) {
  for (const name of names) {
    const walker = document.createTreeWalker(root, NodeFilter.SHOW_TEXT, {
      acceptNode: (n) => (n.parentElement.closest(".term, summary, button, select, option, script")
        ? NodeFilter.FILTER_REJECT : NodeFilter.FILTER_ACCEPT),
    });
    for (let node = walker.nextNode(); node; node = walker.nextNode()) {
      const at = node.data.indexOf(name);
      if (at < 0) continue;
      const rest = node.splitText(at);
      rest.data = rest.data.slice(name.length);
      rest.before(term(name));
      break;
    }
  }
  return root;
}

"""Verdicts in plain language, with what to do: one place for the sentences a maintenance
engineer reads and the recommended actions, for identification, resonance zones, vibration
severity and comparisons. Each function takes the numbers a result already holds (they stay
in the result, one click away in the viewer) and returns ``verdict`` and ``action``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

#: A stiffness or damping factor is reported as changed when its whole 95 % interval lies
#: more than this far from 1: rubber mounts and bearings vary by a few per cent from part
#: to part and with temperature, so a smaller change is no reason to act.
MATERIAL_CHANGE = 0.05
#: A mode has changed between two states when its frequency moved by at least this much:
#: repeated impact tests on one machine agree to about 1 %.
SHIFT_PERCENT = 2.0
#: Pairs of modes with a weaker MAC are not surely the same mode: they are called uncertain.
WEAK_MAC = 0.8
#: A nominal speed this close to a resonance zone (relative) has a small margin.
NEAR_ZONE = 0.10

_NUMBERS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine",
            "ten", "eleven", "twelve")  # fmt: skip

#: ISO 10816 zone meanings (the standards' own descriptions, shortened).
ZONE_MEANING = {
    "A": "the level of a newly commissioned machine",
    "B": "acceptable for unrestricted long-term operation",
    "C": "not acceptable for long-term continuous operation",
    "D": "severe enough to damage the machine",
}


def _count(n: int) -> str:
    return _NUMBERS[n] if 0 <= n < len(_NUMBERS) else str(n)


def _pc(x: float) -> str:
    return f"{100 * x:.0f} %"


def _parts(group: str, elements: Sequence[str]) -> str:
    """'the four isolators' for group 'isolator' of four elements; 'the spindle bearing'."""
    noun = group.replace("_", " ").replace("-", " ").strip()
    if len(elements) == 1:
        return f"the {noun}" if noun == elements[0] else f"the {noun} ({elements[0]})"
    plural = noun if noun.endswith("s") else f"{noun}s"
    return f"the {_count(len(elements))} {plural}"


def _kind(group: str) -> str:
    g = group.lower()
    if any(w in g for w in ("isolat", "mount", "rubber", "pad")):
        return "mount"
    if "bearing" in g:
        return "bearing"
    if "belt" in g:
        return "belt"
    return "other"


def _repair(group: str, softer: bool, parts: str) -> str:
    """What to do about a group whose stiffness fell (``softer``) or rose."""
    kind = _kind(group)
    if kind == "mount":
        return (
            "Inspect the rubber mounts, and replace them if cracked, torn or crushed."
            if softer
            else "Check the mounts for hardening (age, oil, cold) or for debris bridging them."
        )
    if kind == "bearing":
        return (
            f"Check {parts} for wear or lost preload (play, noise, temperature), and replace "
            "them if worn."
            if softer
            else f"Check the preload of {parts}: over-tightened bearings run hot."
        )
    if kind == "belt":
        return (
            "Check the belt tension and the belt for wear."
            if softer
            else ("Check the belt tension: it may be too high.")
        )
    return (
        f"Inspect {parts} and their fixings for looseness or damage."
        if softer
        else f"Check {parts}: something is stiffer than the design (seized, bridged)."
    )


def identification_group(group: Mapping[str, Any], fit_accepted: bool = True) -> dict[str, Any]:
    """The verdict on one element group of an identification report: ``plain`` (a sentence),
    ``action`` and ``changed`` (-1 softer, +1 stiffer, 0 no material change, None unknown).
    Only an identifiable stiffness in a fit the χ² test accepts says how the group is."""
    parts = _parts(group["group"], group["elements"])
    Parts = parts[0].upper() + parts[1:]
    status = group["stiffness_status"]
    if not fit_accepted and status != "not determined":
        return {
            "plain": f"No confident answer about {parts}: the model does not fit these "
            f"measurements within their stated accuracy, so the fitted stiffness "
            f"({_pc(float(group['stiffness_factor']))} of the design) may be wrong.",
            "action": f"Check the measurement and the mode pairing before acting on {parts}.",
            "changed": None,
        }
    factor = float(group["stiffness_factor"])
    lo, hi = (float(v) for v in group["stiffness_interval"])
    std = group.get("stiffness_std")
    spread = (
        f" (± {100 * std:.{1 if std < 0.01 else 0}f} %)"
        if std is not None
        else f" (95 % interval {_pc(lo)}–{_pc(hi)})"
    )
    if status == "not determined":
        return {
            "plain": f"These measurements say nothing about {parts}: no measured mode moves them.",
            "action": f"Measure modes in which {parts} deform before judging them.",
            "changed": None,
        }
    if status == "at bound":
        return {
            "plain": f"The fit pushed the stiffness of {parts} to the end of its search range "
            f"({_pc(factor)}): this is not a confident answer.",
            "action": "Check the measurement and the machine's model before acting on this.",
            "changed": None,
        }
    if status != "identifiable":
        partners = group.get("confounded_with") or []
        trade = f"; it trades off with {', '.join(partners)}" if partners else ""
        why = group.get("stiffness_reason") or ""
        why = f" ({why})" if why else ""
        return {
            "plain": f"These measurements cannot tell how stiff {parts} are: anything from "
            f"{_pc(lo)} to {_pc(hi)} of the design fits{trade}{why}.",
            "action": "Measure more modes (see 'what to measure next') before deciding.",
            "changed": None,
        }
    damping = _damping_words(group)
    if hi < 1 - MATERIAL_CHANGE:
        return {
            "plain": f"{Parts} have lost about {_pc(1 - factor)} of their stiffness{spread}."
            + damping,
            "action": _repair(group["group"], True, parts),
            "changed": -1,
        }
    if lo > 1 + MATERIAL_CHANGE:
        return {
            "plain": f"{Parts} are about {_pc(factor - 1)} stiffer than designed{spread}."
            + damping,
            "action": _repair(group["group"], False, parts),
            "changed": 1,
        }
    if lo >= 1 - MATERIAL_CHANGE and hi <= 1 + MATERIAL_CHANGE:
        return {
            "plain": f"{Parts} show no sign of wear: stiffness {_pc(factor)} of the design"
            f"{spread}." + damping,
            "action": "No action needed for these.",
            "changed": 0,
        }
    return {
        "plain": f"{Parts} may have changed (stiffness {_pc(factor)} of the design{spread}), "
        "but the uncertainty still includes the design value." + damping,
        "action": f"Measure again, with more modes or less noise, before working on {parts}.",
        "changed": None,
    }


def _damping_words(group: Mapping[str, Any]) -> str:
    if group.get("damping_status") != "identifiable":
        return ""
    f = float(group["damping_factor"])
    lo, hi = (float(v) for v in group["damping_interval"])
    if hi < 1 - MATERIAL_CHANGE:
        return f" Their damping fell to about {_pc(f)}."
    if lo > 1 + MATERIAL_CHANGE:
        return f" Their damping rose to about {_pc(f)}."
    return ""


def identification(report: Mapping[str, Any]) -> dict[str, Any]:
    """The whole identification in words: which parts changed, the largest frequency change
    that shows it, and what to do; each group gets ``plain`` and ``action`` too."""
    fit = report.get("goodness_of_fit") or {}
    accepted = fit.get("acceptable") is not False
    groups = [dict(g) | identification_group(g, accepted) for g in report["groups"]]
    changed = [g for g in groups if g["changed"] in (-1, 1)]
    unknown = [g for g in groups if g["changed"] is None]
    sentences = [g["plain"] for g in changed]
    actions = [g["action"] for g in changed]
    rows = report.get("residuals") or []
    if changed and rows:
        r = max(rows, key=lambda r: abs(r["model_hz"] / r["baseline_hz"] - 1))
        went = "fell" if r["model_hz"] < r["baseline_hz"] else "rose"
        sentences.append(
            f"The largest change: mode {r['model_mode']} {went} from {r['baseline_hz']:.1f} "
            f"to {r['model_hz']:.1f} Hz."
        )
    if not changed:
        sure = [g for g in groups if g["changed"] == 0]
        if sure:
            names = ", ".join(_parts(g["group"], g["elements"]) for g in sure)
            sentences.append(f"No sign of wear: {names} are within "
                             f"{_pc(MATERIAL_CHANGE)} of their design stiffness.")  # fmt: skip
        if not unknown:
            actions.append("No action needed; measure again at the next inspection.")
    if unknown:
        sentences.append(" ".join(g["plain"] for g in unknown))
        actions.append(next(iter(report.get("measure_next") or []), unknown[0]["action"]))
    if not accepted:
        worst = ", ".join(f"{f:.2f}" for f in fit.get("worst_hz") or [])
        sentences.insert(0, "The model does not match the measurement within its stated "
                            "accuracy, so none of this is a confident answer."
                         + (f" The modes at {worst} Hz fit worst." if worst else ""))  # fmt: skip
        actions = [
            "Check the measurement before replacing parts: the pairing of the modes that fit "
            "worst (another model mode close by), a mode the model lacks (a part or the "
            "foundation), a bad pole or sensor, and the stated errors."
        ]
    return {
        "verdict": " ".join(sentences),
        "action": " ".join(dict.fromkeys(actions)),
        "groups": [{k: v for k, v in g.items() if k != "changed"} for g in groups],
    }


#: Whom the advice is for: a design not yet built ("move the mode: …") or a machine in
#: service ("plan a repair at the next stop").
Context = Literal["design", "service"]

_SERVICE_SEVERITY = {
    "A": "No action needed.",
    "B": "No action needed; keep the machine under routine monitoring.",
    "C": "Plan a repair at the next stop: balance the rotors and check the bearings and "
    "mounts; avoid long runs at this speed until then.",
    "D": "Do not run at this speed: balance the rotors and check the bearings before "
    "further use, or choose a speed outside the resonance zones.",
}
_DESIGN_SEVERITY = {
    "A": "No change needed.",
    "B": "No change needed: zone B allows unrestricted operation (a finer balance grade, "
    "or a mode moved away from this speed, would bring it to zone A).",
    "C": "Change the design before it runs: move the modes away from this speed (stiffer "
    "or softer isolators: Suggest isolators) or specify a finer balance grade.",
    "D": "Not acceptable as designed: move the modes away from this speed (Suggest "
    "isolators), specify a finer balance grade, or choose another nominal speed.",
}


def severity(
    unb: Mapping[str, Any], drive_body: str, context: Context = "service"
) -> dict[str, str]:
    """The vibration severity at the nominal speed in words, judged at the worst point;
    the advice worded for ``context``."""
    rpm = float(unb["nominal_rpm"])
    points = unb["points"]
    if not points:
        return {"verdict": "No measurement point was given.", "action": "Add points."}
    order = "ABCD"
    worst = max(points, key=lambda p: (order.index(p["nominal_zone"]),
                                       p["nominal_velocity_rms_mm_s"] or float("inf")))  # fmt: skip
    zone = worst["nominal_zone"]
    v = worst["nominal_velocity_rms_mm_s"]
    level = "unbounded (an undamped resonance)" if v is None else f"{v:.1f} mm/s RMS"
    text = (
        f"At {rpm:.0f} rpm of the {drive_body} the vibration is highest at the "
        f"{worst['label']}: {level}, zone {zone}, {ZONE_MEANING[zone]}."
    )
    calm = [p for p in points if p["nominal_zone"] == "A" and p is not worst]
    if zone != "A" and calm:
        text += f" The {calm[0]['label']} stays in zone A."
    action = (_DESIGN_SEVERITY if context == "design" else _SERVICE_SEVERITY)[zone]
    return {"verdict": text, "action": action}


def resonance_action(
    zones: Sequence[Mapping[str, Any]], inside: Sequence[Mapping[str, Any]], nominal: float,
    drive_body: str, context: Context = "service",
) -> str:  # fmt: skip
    """What to do about the nominal speed's place among the resonance zones, worded for
    ``context``."""
    if context == "design":
        return _design_resonance_action(zones, inside, nominal, drive_body)
    if inside:
        z = inside[0]
        a, b = z["drive_rpm"]
        return (
            f"Avoid running long at this speed: move the {drive_body}'s speed outside "
            f"{a:.0f}–{b:.0f} rpm (the zone of mode {z['mode']}), or lower the excitation by "
            f"balancing the {z['rotor']}."
        )
    if not zones:
        return "No action needed: no resonance zone lies in the operating range."
    near = min(zones, key=lambda z: distance_rpm(z, nominal))
    gap = distance_rpm(near, nominal)
    if gap <= NEAR_ZONE * max(nominal, 1e-300):
        edge = min(near["drive_rpm"], key=lambda v: abs(v - nominal))
        return (
            f"The margin is small ({100 * gap / nominal:.0f} %): keep the {drive_body} away "
            f"from {edge:.0f} rpm, and check for resonance when the speed is changed."
        )
    return "No action needed: the nominal speed is well clear of every resonance zone."


def _design_resonance_action(
    zones: Sequence[Mapping[str, Any]], inside: Sequence[Mapping[str, Any]], nominal: float,
    drive_body: str,
) -> str:  # fmt: skip
    """The resonance advice for a design: move the mode, not plan a repair."""
    if inside:
        z = inside[0]
        a, b = z["drive_rpm"]
        return (
            f"Move the mode: change the design so that mode {z['mode']} leaves "
            f"{a:.0f}–{b:.0f} rpm of the {drive_body} (stiffer or softer isolators: Suggest "
            "isolators), or choose a nominal speed outside that zone."
        )
    if not zones:
        return "No change needed: no resonance zone lies in the operating range."
    near = min(zones, key=lambda z: distance_rpm(z, nominal))
    gap = distance_rpm(near, nominal)
    if gap <= NEAR_ZONE * max(nominal, 1e-300):
        edge = min(near["drive_rpm"], key=lambda v: abs(v - nominal))
        return (
            f"The margin is small ({100 * gap / nominal:.0f} %): move the modes further from "
            f"{edge:.0f} rpm of the {drive_body}, so that the isolators' tolerance cannot "
            "bring a resonance to the nominal speed."
        )
    return "No change needed: the nominal speed is well clear of every resonance zone."


def distance_rpm(zone: Mapping[str, Any], nominal: float) -> float:
    """How far the nominal speed is from a zone, drive rpm (0 inside it)."""
    a, b = zone["drive_rpm"]
    return float(max(a - nominal, nominal - b, 0.0))


def comparison(pairs: Sequence[Mapping[str, Any]]) -> dict[str, str]:
    """Two states' MAC-paired modes in words: did the machine change, and how much."""
    if not pairs:
        return {"verdict": "There are no elastic modes to compare.", "action": "No action."}
    moved = [p for p in pairs if abs(p["shift_percent"]) >= SHIFT_PERCENT]
    weak = [p for p in pairs if p["mac"] < WEAK_MAC]
    top = max(pairs, key=lambda p: abs(p["shift_percent"]))
    doubt = (
        f" {_count(len(weak)).capitalize()} pair(s) are uncertain: their shapes differ "
        f"(MAC below {WEAK_MAC:g})."
        if weak
        else ""
    )
    if not moved:
        return {
            "verdict": f"The modes have not changed: the largest shift is "
            f"{abs(top['shift_percent']):.1f} % (mode {top['mode_b']})." + doubt,
            "action": "No action needed.",
        }
    went = "fell" if top["shift_percent"] < 0 else "rose"
    return {
        "verdict": f"{_count(len(moved)).capitalize()} of {len(pairs)} modes changed by "
        f"{SHIFT_PERCENT:g} % or more. The largest: mode {top['mode_b']} "
        f"({top['dominant_dof_b']}) {went} from {top['frequency_a_hz']:.2f} to "
        f"{top['frequency_b_hz']:.2f} Hz ({top['shift_percent']:+.1f} %)." + doubt,
        "action": "Something in the machine has changed: measure its modes and run "
        "Identify to find which part, then inspect that part.",
    }

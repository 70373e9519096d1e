"""``SearchProposer``: μDrive repairs without an LLM, by a budgeted search verified in the simulator.

It sees what an LLM would see and nothing else: the violated law (its formula), the
localised moments, the record's scenes at those moments, the planner defaults and the
μDrive catalogue. It never reads the scenario's name, description or hints, and holds no
table of answers. Its only oracle is the simulator, through a ``Verifier`` (robustness of
the law on replays with a candidate applied). ``docs/repair.md`` walks through it.

**Building blocks.**

* *Conditions* come from the law's atoms. Every signal the violated sub-rule reads
  (``trafficLightAhead.color``, ``stoplineAhead``, ``NPCAhead``, ``isTrafficJam``, ...) maps
  to the μDrive sensed variables that measure the same thing (``mudrive.state.LAWBREAKER_SENSED``:
  what ``lawbreaker_columns`` derives from it, then the stand-ins); every catalogue condition reading one of those is
  instantiated with the value the scene had at the moments: a distance threshold is the
  larger of the near-miss and violation values rounded up (the rule is on from the near
  miss to the violation), an enum or flag is its value at the violation moment. A guard is
  a conjunction of such conditions (``always`` is the empty guard).
* *Actions* come from the catalogue: every action that sets a ``PlannerParameters`` field
  (values on a grid around the Apollo default: ½×, 2×, 4× for distances; for speeds the
  speed constants of the law and ½×, ¾× the ego's speed at the near miss; the other end of
  a ratio; the opposite of a flag) and every manoeuvre (each enum value).

**The search** (budget ``SearchConfig.budget_runs`` simulator runs; a memo makes repeats free):

1. *screen*: every parameter action under ``always`` and every manoeuvre under each guard
   (an unconditional ``stop`` or ``wait`` can never finish a journey, so manoeuvres always
   get a guard), each on ``screen_seeds`` runs, the violating seed first; the score is
   (pass, ρ, how late the first violation comes, progress to the destination), averaged
   over the runs — ρ alone is flat for laws made of flags. Passes under ``always`` end the
   screen only once half its budget is spent (guarded passes end it at once);
2. *refine*: for the ``refine_top`` actions that raised the score most, more values along
   the direction that helped (towards the default and beyond the best value);
3. *localise*: each passing action, and each manoeuvre that helped under its guard, again
   under each guard, so a repair can act only in the situation the law is about; then
   *narrow* the passing guards (each ``≤`` threshold halved and lowered by a quarter);
4. *combine*: when nothing passes, the best actions two by two in one rule;
5. *confirm*: the best candidates on ``confirm_seeds`` runs. Candidates are returned by
   pass rate; among those that pass, the smallest program (rules + conditions + actions)
   comes first, ties going to the smaller change from the defaults (the least invasive
   value), then guarded and unguarded programs alternate, so that a repair the regression
   suite rejects has a differently shaped runner-up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any

from mudrive.parameters import APOLLO_9_DEFAULTS
from mudrive.state import LAWBREAKER_SENSED

from .config import SearchConfig
from .errors import FixdriveInputError, ProposalError
from .protocols import Proposals, Provenance, RepairCandidate, RepairRequest

__all__ = ["Condition", "Action", "Candidate", "SearchProposer", "spec_atoms", "conditions_for", "actions_for"]

# The road situation of a scene (where the ego is, what it is doing): guards built from these
# say *where* a repair acts, whatever the law reads (docs/repair.md, "Conditions from the
# scene": the law says what broke, the scene where and who was there).
CONTEXT_SENSED: tuple[str, ...] = (
    # the road users involved: an oncoming vehicle (its gap and time to reach the ego), a static obstacle ahead
    "oncoming_vehicle_distance_m",
    "oncoming_vehicle_time_s",
    "front_static_obstacle_distance_m",
    "turn_type",
    "in_junction",
    "junction_distance_m",
    "stop_sign_distance_m",
    "traffic_light_distance_m",
    "traffic_light_color",
    "in_fast_lane",
    "junction_jammed",
    "raining",
    "snowing",
    "foggy",
    "visibility_m",
)

# the road users among them: a guard pairs one of these with one map condition (an oncoming vehicle
# while near the junction), so a repair acts only when both the place and the other road user are there
_EGO_STATE = frozenset({"ego_speed_kmh", "ego_stopped"})
_MANOEUVRE = frozenset({"turn_type"})
_WEATHER = ("foggy", "raining", "snowing")
_ROAD_USERS = frozenset({"oncoming_vehicle_distance_m", "oncoming_vehicle_time_s", "front_static_obstacle_distance_m"})

# the distance a threshold is rounded up to (metres), so guards read like a person wrote them
_ROUND_M = 5.0
# manoeuvres that hold the car: without a guard they can never finish a journey
_HOLDING = frozenset({"stop", "wait"})
# candidates per screening batch: enough to keep a few workers busy, few enough to stop early
_CHUNK = 8


# ------------------------------------------------------------------ building blocks


@dataclass(frozen=True)
class Condition:
    """One μDrive condition call: ``name(args)``, with why it was built."""

    name: str
    args: tuple[Any, ...] = ()
    negated: bool = False
    why: str = ""

    def text(self) -> str:
        return ("!" if self.negated else "") + _call(self.name, self.args)


@dataclass(frozen=True)
class Action:
    name: str
    args: tuple[Any, ...] = ()
    sets: str | None = None  # the PlannerParameters field, None for a manoeuvre
    default: Any = None

    def text(self) -> str:
        return _call(self.name, self.args)

    @property
    def manoeuvre(self) -> bool:
        return self.sets is None

    @property
    def change(self) -> float:
        if self.sets is None or not self.args:
            return 1.0
        v = self.args[0]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return 1.0
        d = self.default
        if d is None or isinstance(d, bool):
            return 1.0
        return abs(float(v) - float(d)) / max(abs(float(d)), 1.0)


@dataclass(frozen=True)
class Candidate:
    """A program as the search builds it: one or more rules of (guard, actions)."""

    rules: tuple[tuple[tuple[Condition, ...], tuple[Action, ...]], ...]
    stage: str = "screen"

    @property
    def size(self) -> int:
        return sum(1 + len(g) + len(a) for g, a in self.rules)

    @property
    def change(self) -> float:
        """How far the actions move the planner from its defaults (relative; a manoeuvre counts 1):
        among programs of one size, the least invasive repair is preferred."""
        return sum(a.change for _, acts in self.rules for a in acts)

    def text(self) -> str:
        out = []
        for i, (guard, actions) in enumerate(self.rules, start=1):
            name = f"repair {i}" if len(self.rules) > 1 else "repair"
            lines = [f'rule "{name}"', "trigger", "  always"]
            if guard:
                lines.append("condition")
                lines += [f"  {c.text()}" for c in guard]
            lines.append("then")
            lines += [f"  {a.text()}" for a in actions]
            lines.append("end")
            out.append("\n".join(lines))
        return "\n\n".join(out) + "\n"


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if v.is_integer():
            return str(int(v))
        return f"{v:.3g}" if abs(v) < 1 else f"{v:.1f}".rstrip("0").rstrip(".")
    return str(v)


def _call(name: str, args: tuple[Any, ...]) -> str:
    return name if not args else f"{name}({', '.join(_fmt(a) for a in args)})"


# ------------------------------------------------------------------ spec atoms


def spec_atoms(formula: Any) -> tuple[tuple[str, float | None], ...]:
    """Every (signal, constant it is compared with or None) in a formula, in formula order."""
    from stlrobust import ast

    out: list[tuple[str, float | None]] = []

    def terms(node: Any) -> list[str]:
        if isinstance(node, ast.Signal):
            return [node.name]
        return [s for child in _children(node) for s in terms(child)]

    def consts(node: Any) -> list[float]:
        if isinstance(node, ast.Const):
            return [float(node.value)]
        return [c for child in _children(node) for c in consts(child)]

    def walk(node: Any) -> None:
        if isinstance(node, ast.Compare):
            names = terms(node.left) + terms(node.right)
            values = consts(node.left) + consts(node.right)
            for n in names:
                item = (n, values[0] if values else None)
                if item not in out:
                    out.append(item)
            return
        if isinstance(node, ast.Signal):
            if (node.name, None) not in out:
                out.append((node.name, None))
            return
        for child in _children(node):
            walk(child)

    walk(formula)
    return tuple(out)


def _children(node: Any) -> list[Any]:
    import dataclasses

    if not dataclasses.is_dataclass(node):
        return []
    out = []
    for f in dataclasses.fields(node):
        if f.name == "span":
            continue
        v = getattr(node, f.name)
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            out.append(v)
    return out


# ------------------------------------------------------------------ conditions from the scene


def _round_up(x: float, step: float = _ROUND_M) -> float:
    return float(max(step, math.ceil((x + 0.5) / step) * step))


def conditions_for(
    atoms: Sequence[tuple[str, float | None]],
    near: Any,
    violation: Any,
    catalogue: Any,
) -> tuple[Condition, ...]:
    """Catalogue conditions over the sensed variables the atoms map to, valued from the moments.

    ``near`` and ``violation`` are ``mudrive.SensedState`` of the two moments. A condition is
    kept only when it holds at the violation moment (it is about the broken situation).
    """
    wanted: list[str] = []
    for signal, _ in atoms:
        for var in LAWBREAKER_SENSED.get(signal, ()):
            if var not in wanted:
                wanted.append(var)
    return _conditions_over(wanted, near, violation, catalogue)


def context_conditions(
    near: Any, violation: Any, catalogue: Any, *, exclude: Sequence[str] = (), at_violation: bool = True
) -> tuple[Condition, ...]:
    """Conditions on the situation (``CONTEXT_SENSED``) valued from the moment ``near``.

    They say where the ego was and who was there when things went wrong (turning left, in a
    junction, near a stop sign, an oncoming vehicle 40 m away), so a repair guarded by them
    acts only there. A condition on the map or the weather must hold at ``violation`` too
    (the broken situation); one on a road user need not: at a collision the other vehicle is
    beside the ego, no longer ahead of it, and a stop behind an obstacle has it closest.
    """
    out = []
    found = _conditions_over(CONTEXT_SENSED, near, near, catalogue)
    for c in found:
        if c.name in exclude:
            continue
        var = catalogue.condition(c.name).sensed.sensed
        if var not in _ROAD_USERS and not _holds(catalogue, c, violation):
            continue
        out.append(Condition(c.name, c.args, c.negated, c.why.replace("at the near miss and", "at the moment, and").replace("held at the violation", "held at the moment")))
    if not at_violation:
        return tuple(out)
    # the manoeuvre and the place at the violation itself where the moment had none: a left turn is
    # planned only inside the junction, which the car may enter after the near miss. (A road user's
    # value at the violation says nothing: at a collision the other vehicle is beside the ego.)
    have = {catalogue.condition(c.name).sensed.sensed for c in found}
    late = [v for v in CONTEXT_SENSED if v not in have and v not in _ROAD_USERS]
    for c in _conditions_over(late, violation, violation, catalogue):
        if c.name not in exclude and all(c.name != o.name for o in out):
            out.append(c)
    return tuple(out)


def _holds(catalogue: Any, cond: Condition, state: Any) -> bool:
    """Whether a condition built here holds in a sensed state (the catalogue's predicate, evaluated directly)."""
    spec = catalogue.condition(cond.name)
    pred = spec.sensed
    value = getattr(state, pred.sensed)
    if pred.operand is None:
        return True
    operand = pred.operand.const if pred.operand.param is None else (cond.args[0] if cond.args else None)
    if pred.comparison == "<=":
        ok = value <= operand
    elif pred.comparison == ">=":
        ok = value >= operand
    else:
        ok = value == operand
    return (not ok) if cond.negated else bool(ok)


def guard_activity(catalogue: Any, guard: Sequence[Condition], states: Sequence[Any]) -> float:
    """The share of ``states`` in which every condition of ``guard`` holds (1.0 for ``always``)."""
    if not guard:
        return 1.0
    if not states:
        return 0.0
    return sum(all(_holds(catalogue, c, s) for c in guard) for s in states) / len(states)


def _conditions_over(wanted: Sequence[str], near: Any, violation: Any, catalogue: Any) -> tuple[Condition, ...]:
    out: list[Condition] = []
    seen: set[str] = set()
    for var in wanted:
        for spec in catalogue.conditions:
            if spec.sensed.sensed != var or spec.name in seen:
                continue
            cond = _instantiate(spec, var, near, violation, catalogue)
            if cond is not None:
                seen.add(spec.name)
                out.append(cond)
    return tuple(out)


def _instantiate(spec: Any, var: str, near: Any, violation: Any, catalogue: Any) -> Condition | None:
    pred = spec.sensed
    if var == "visibility_m" and not any(getattr(st, w) for st in (near, violation) for w in _WEATHER):
        return None  # clear weather reports its nominal visibility: a guard on it would hold everywhere
    v_now = getattr(violation, var)
    v_near = getattr(near, var)
    params = spec.params
    operand = pred.operand
    if pred.comparison == "<=" and operand is not None and operand.param is not None and len(params) == 1:
        p = params[0]
        vals = [x for x in (v_near, v_now) if isinstance(x, (int, float)) and math.isfinite(x)]
        if not vals or not math.isfinite(v_now):
            return None
        step = _ROUND_M if p.unit == "m" else 5.0
        thr = min(_round_up(max(vals), step), p.max if p.max is not None else math.inf)
        if max(vals) > thr:
            return None  # beyond the parameter's range: the condition would not hold
        return Condition(spec.name, (thr,), why=f"{var} was {_fmt(float(v_near))} at the near miss and {_fmt(float(v_now))} at the violation")
    if pred.comparison == ">=" and operand is not None and operand.param is not None and len(params) == 1:
        p = params[0]
        vals = [x for x in (v_near, v_now) if isinstance(x, (int, float)) and math.isfinite(x)]
        if not vals:
            return None
        thr = max(0.0, math.floor(min(vals) / 5.0) * 5.0)
        if thr <= (p.min if p.min is not None else 0.0):
            return None  # "at least the minimum" always holds: no guard
        return Condition(spec.name, (thr,), why=f"{var} was {_fmt(float(v_near))} at the near miss and {_fmt(float(v_now))} at the violation")
    if pred.comparison == "==":
        if operand is not None and operand.param is not None and len(params) == 1:
            p = params[0]
            if p.type == "enum":
                if v_now in ("black", "none") or (p.enum and v_now not in p.enum):
                    return None
                return Condition(spec.name, (v_now,), why=f"{var} was {v_now} at the violation")
            if p.type == "bool":
                if not bool(v_now):
                    return None
                return Condition(spec.name, (True,), why=f"{var} held at the violation")
            return None
        if not params and operand is not None and operand.const is not None:
            if getattr(violation, var) == operand.const and operand.const is True:
                return Condition(spec.name, (), why=f"{var} held at the violation")
    return None


# ------------------------------------------------------------------ actions from the catalogue


def _clip(v: float, p: Any) -> float:
    lo = p.min if p.min is not None else -math.inf
    hi = p.max if p.max is not None else math.inf
    return float(min(hi, max(lo, v)))


def _nice(v: float, unit: str) -> float:
    if unit == "ratio":
        return round(v, 2)
    if abs(v) >= 10:
        return float(round(v))
    return round(v, 1)


def action_values(spec: Any, default: Any, *, speed_constants_kmh: Sequence[float], ego_speed_kmh: float) -> list[tuple[Any, ...]]:
    """Argument tuples to try for one action (see the module docstring)."""
    params = spec.params
    if not params:
        return [()]
    if len(params) == 1:
        p = params[0]
        if p.type == "bool":
            return [(not bool(default),)] if default is not None else [(True,), (False,)]
        if p.type == "enum":
            return [(v,) for v in (p.enum or ())]
        if p.type in ("number", "integer"):
            vals: list[float] = []
            if p.unit == "km/h":
                base = [c - 2.0 for c in speed_constants_kmh if c > 2.0]
                if ego_speed_kmh > 5:
                    base += [0.5 * ego_speed_kmh, 0.75 * ego_speed_kmh]
                if default is not None and default > 0:
                    base += [0.5 * default, 1.5 * default]
                vals = base
            elif p.unit == "ratio":
                d = 0.0 if default is None else float(default)
                vals = [1.0 if d < 0.5 else 0.2, 0.5 if d < 0.3 or d > 0.7 else 1.0]
            else:
                d = float(default) if default else (p.max or 10.0) / 10.0
                vals = [0.5 * d, 2.0 * d, 4.0 * d]
            out: list[tuple[Any, ...]] = []
            for v in vals:
                v = _nice(_clip(v, p), p.unit)
                if p.type == "integer":
                    v = int(round(v))
                if (default is None or abs(v - float(default)) > 1e-9) and (v,) not in out:
                    out.append((v,))
            return out
        return []
    # several parameters (change_lane(direction, times), all_change_lane(direction, allowed))
    combos: list[tuple[Any, ...]] = [()]
    for p in params:
        if p.type == "enum":
            choices: list[Any] = list(p.enum or ())
        elif p.type == "bool":
            choices = [False] if default in (None, True) else [True]
        elif p.type == "integer":
            choices = [int(p.min) if p.min is not None else 1]
        else:
            return []
        combos = [c + (x,) for c in combos for x in choices]
    return combos


def actions_for(catalogue: Any, defaults: Any, *, speed_constants_kmh: Sequence[float] = (), ego_speed_kmh: float = 0.0) -> tuple[Action, ...]:
    """Every catalogue action with the values the screen tries (one ``Action`` per value)."""
    out: list[Action] = []
    for spec in catalogue.actions:
        fields = spec.fields_set()
        field_name = fields[0] if fields else None
        default = getattr(defaults, field_name) if field_name is not None and hasattr(defaults, field_name) else None
        if len(fields) > 1:  # a template over an enum (allow_lane_change_{direction}): both default True
            default = getattr(defaults, fields[0], None)
        for args in action_values(spec, default, speed_constants_kmh=speed_constants_kmh, ego_speed_kmh=ego_speed_kmh):
            out.append(Action(spec.name, args, field_name, default))
    return tuple(out)


# ------------------------------------------------------------------ the proposer


@dataclass
class _Trail:
    """What the search evaluated: (candidate, summary) in evaluation order."""

    items: list[tuple[Candidate, Any]] = field(default_factory=list)
    by_text: dict[str, tuple[Candidate, Any]] = field(default_factory=dict)


@dataclass
class _Run:
    """One search's budget and trail: the stages evaluate through it, so the budget is shared."""

    verifier: Any
    catalogue: Any
    seeds: tuple[int, ...]
    budget: int
    search_budget: int  # the budget less what confirming the finalists needs
    start_runs: int
    base_score: tuple[float, ...]
    trail: _Trail = field(default_factory=_Trail)

    def spent(self) -> int:
        return self.verifier.runs - self.start_runs

    def evaluate(self, cands: Sequence[Candidate], limit: int) -> None:
        """Evaluate the new, valid candidates on the screen's seeds, as many as ``limit`` leaves room for."""
        fresh: list[Candidate] = []
        for c in cands:
            text = c.text()
            if text in self.trail.by_text or text in {f.text() for f in fresh} or not _valid(text, self.catalogue):
                continue
            fresh.append(c)
        # respect the budget: cut the batch to what is left
        left = limit - self.spent()
        fresh = fresh[: max(0, left // max(1, len(self.seeds)))]
        if not fresh:
            return
        summaries = self.verifier.evaluate([c.text() for c in fresh], self.seeds)
        for c, s in zip(fresh, summaries):
            self.trail.items.append((c, s))
            self.trail.by_text[c.text()] = (c, s)

    def passing(self) -> int:
        return sum(s.pass_rate == 1.0 for _, s in self.trail.items)

    def situational(self) -> int:
        """Passing programs with a guard."""
        return sum(s.pass_rate == 1.0 and any(g for g, _ in c.rules) for c, s in self.trail.items)


class SearchProposer:
    """``RepairProposer`` that searches μDrive programs and verifies them in the simulator.

    ``verifier`` is a ``fixdrive_core.verify.Verifier`` for the scenario being repaired (the
    pipeline binds one with ``bind``). ``catalogue`` defaults to the shipped one. The
    search's trail (every candidate evaluated, its score) is returned in ``Proposals.tried``.
    """

    name = "search"

    def __init__(self, verifier: Any = None, *, catalogue: Any = None, config: SearchConfig | None = None) -> None:
        self.verifier = verifier
        self._catalogue = catalogue
        self.config = config or SearchConfig()

    def bind(self, verifier: Any) -> "SearchProposer":
        """The same proposer with ``verifier`` as its oracle."""
        return SearchProposer(verifier, catalogue=self._catalogue, config=self.config)

    @property
    def catalogue(self) -> Any:
        if self._catalogue is None:
            import mudrive

            self._catalogue = mudrive.default_catalogue()
        return self._catalogue

    # -- the situation
    def _moments(self, request: RepairRequest) -> tuple[int, int]:
        lm = request.moments
        if lm.violation is None:
            raise FixdriveInputError(f"law {lm.law!r} is not violated in this record: nothing to repair")
        near = lm.near_miss.index if lm.near_miss is not None else lm.violation.index
        return near, lm.violation.index

    def _formula(self, request: RepairRequest) -> Any:
        import stlrobust

        if request.formula is None:
            raise FixdriveInputError("the search proposer needs the law's formula (RepairRequest.formula)")
        spec = stlrobust.compile(request.formula)
        law = request.moments.law
        laws = dict(spec.laws) if spec.laws else {}
        target = laws.get(law, spec)
        sub = request.moments.violation.sub_rule if request.moments.violation is not None else None
        if sub and sub in spec.definitions:
            return spec.definitions[sub], target.formula
        if sub:
            from .localise import split_sub_rules

            for name, node in split_sub_rules(target.formula, spec.definitions, law):
                if name == sub:
                    return node, target.formula
        return target.formula, target.formula

    def situation(self, request: RepairRequest) -> dict[str, Any]:
        """The atoms, sensed states and conditions the search builds its guards from."""
        from .sensing import sensed_states

        sub_formula, law_formula = self._formula(request)
        atoms = spec_atoms(sub_formula)
        near_k, viol_k = self._moments(request)
        states = sensed_states(request.record)
        near, viol = states[near_k], states[viol_k]
        conditions = conditions_for(atoms, near, viol, self.catalogue)
        context = context_conditions(near, viol, self.catalogue, exclude=[c.name for c in conditions])
        # the same situation one planning horizon earlier: the decisions that led to the near
        # miss were taken up to a trajectory's length before it (Apollo plans 8 s ahead,
        # FLAGS_trajectory_time_length), so a guard may have to reach back that far
        # (one and two horizons back: the car may have waited at a stop line in between)
        early_k = _index_before(request.record, near_k, self.config.lead_s)
        far_k = _index_before(request.record, near_k, 2 * self.config.lead_s)
        approach_list: list[Condition] = []
        for k in (far_k, early_k):
            lead = scenes_time(request.record, near_k) - scenes_time(request.record, k)
            # the law's own conditions are valued again here: the light 90 m ahead on the approach is
            # another guard than the light 20 m ahead at the near miss (only an identical one is dropped)
            for c in context_conditions(states[k], viol, self.catalogue, at_violation=False):
                if any(c.name == o.name and c.args == o.args for o in conditions):
                    continue
                if c not in context and c.name not in {a.name for a in approach_list}:
                    why = c.why.replace("at the near miss", f"{lead:.0f} s before the near miss")
                    approach_list.append(Condition(c.name, c.args, c.negated, why))
        approach = tuple(approach_list)
        speed_consts = sorted({c for s, c in spec_atoms(law_formula) if s == "speed" and c is not None and c > 5.0})
        lm = request.moments
        scenes = request.record.scenes
        return {
            "law": lm.law,
            "sub_rule": lm.violation.sub_rule if lm.violation is not None else None,
            "near_time_s": scenes[near_k].time_s - scenes[0].time_s,
            "violation_time_s": scenes[viol_k].time_s - scenes[0].time_s,
            "atoms": atoms,
            "near": near,
            "violation": viol,
            "near_index": near_k,
            "violation_index": viol_k,
            "conditions": conditions,
            "context": context,
            "approach": approach,
            "early_index": early_k,
            "states": states,
            "speed_constants_kmh": tuple(speed_consts),
        }

    def guards(
        self, conditions: Sequence[Condition], context: Sequence[Condition] = (), approach: Sequence[Condition] = ()
    ) -> list[tuple[Condition, ...]]:
        """Non-empty guards: the conjunction of the law's conditions, that of the situation at
        the near miss, that of the approach to it, then each condition alone (the law's first)."""
        out: list[tuple[Condition, ...]] = []
        for group in (conditions, context, approach):
            conj = tuple(group[: self.config.max_conditions])
            if conj and conj not in out:
                out.append(conj)
        # a road user with a place: the oncoming vehicle while near the junction, the obstacle before the light
        cat = self.catalogue
        law_users = [c for c in conditions if cat.condition(c.name).sensed.sensed in _ROAD_USERS]
        for group in (context, approach):
            # the road users the law reads (the oncoming vehicle of a collision) pair with the places too
            users = law_users + [c for c in group if cat.condition(c.name).sensed.sensed in _ROAD_USERS]
            places = [c for c in group if cat.condition(c.name).sensed.sensed not in _ROAD_USERS]
            # the manoeuvre first (a left turn while the oncoming vehicle is near), then the places
            places.sort(key=lambda c: cat.condition(c.name).sensed.sensed not in _MANOEUVRE)
            for u in users:
                for p in places[:2]:
                    if (u, p) not in out:
                        out.append((u, p))
        for c in (*conditions, *context, *approach):
            # the ego's own speed says nothing about the situation: alone it would be a global change
            if (c,) not in out and cat.condition(c.name).sensed.sensed not in _EGO_STATE:
                out.append((c,))
        return out

    # -- the protocol
    def propose(self, request: RepairRequest, n: int) -> Proposals:
        """The five stages of the module docstring, in order, on one budget of simulator runs."""
        if n < 1:
            raise FixdriveInputError(f"n must be at least 1, got {n}")
        if self.verifier is None:
            raise ProposalError(self.name, "the search proposer has no simulator to verify with", hint="use Pipeline, or SearchProposer(verifier=...)")
        sit = self.situation(request)
        defaults = request.defaults or APOLLO_9_DEFAULTS
        actions = actions_for(
            self.catalogue, defaults, speed_constants_kmh=sit["speed_constants_kmh"], ego_speed_kmh=float(sit["near"].ego_speed_kmh)
        )
        guards = self.guards(sit["conditions"], sit["context"], sit["approach"])
        run = self._start(request, n)
        self._screen(run, actions, guards)
        self._refine(run)
        self._localise(run, guards)
        self._narrow(run)
        if not run.passing():
            self._combine(run)
        order, confirmed = self._confirm(run, sit["states"], n)
        return self._proposals(order[:n], run.trail, confirmed, sit, run.base_score, n, run.spent())

    # -- the stages
    def _start(self, request: RepairRequest, n: int) -> _Run:
        """The budget and the baseline: the scenario at the defaults on the screen's seeds."""
        cfg = self.config
        ver = self.verifier
        seeds = self._screen_seeds(request)
        budget = cfg.budget_runs
        start_runs = ver.runs
        baseline = ver.evaluate([None], seeds)[0]
        # keep enough of the budget to confirm the finalists
        reserve = min(budget // 3, cfg.confirm_seeds * max(n, cfg.confirm_top))
        return _Run(ver, self.catalogue, seeds, budget, budget - reserve, start_runs, baseline.score)

    def _screen(self, run: _Run, actions: Sequence[Action], guards: Sequence[tuple[Condition, ...]]) -> None:
        """1. screen, in rounds: the first value of every action, then the second, ...; parameter
        actions under `always`, manoeuvres under the guards (and under `always` unless they hold
        the car); stop early once enough candidates pass."""
        cfg = self.config
        params = [a for a in actions if not a.manoeuvre]
        manoeuvres = [a for a in actions if a.manoeuvre]
        by_param: dict[str, list[Candidate]] = {}
        for a in params:
            by_param.setdefault(a.name, []).append(Candidate((((), (a,)),)))
        by_manoeuvre: dict[str, list[Candidate]] = {}
        for a in manoeuvres:
            options = [] if a.name in _HOLDING else [Candidate((((), (a,)),))]
            options += [Candidate(((g, (a,)),)) for g in guards[: cfg.screen_guards]]
            by_manoeuvre.setdefault(a.name + repr(a.args), []).extend(options)
        # parameter and manoeuvre actions alternate, so a small budget still sees both kinds
        p_lists, m_lists = list(by_param.values()), list(by_manoeuvre.values())
        lists = [x for pair in zip(p_lists, m_lists) for x in pair]
        lists += p_lists[len(lists) // 2 :] + m_lists[len(lists) // 2 :]
        screen = [v[r] for r in range(max((len(v) for v in lists), default=0)) for v in lists if r < len(v)]
        for k in range(0, len(screen), _CHUNK):
            run.evaluate(screen[k : k + _CHUNK], run.search_budget)
            # passes under `always` end the screen only once half its budget is spent: the pipeline
            # prefers a repair that acts in the situation only, and the manoeuvres under their guards
            # come in the later rounds (the rest of the budget is the refine and localise stages')
            if run.situational() >= cfg.stop_after_passing or run.spent() >= run.search_budget:
                break
            if run.passing() >= cfg.stop_after_passing and run.spent() >= run.search_budget // 2:
                break

    def _refine(self, run: _Run) -> None:
        """2. refine the values of the actions that helped most."""
        trail = run.trail
        singles = [(c, s) for c, s in trail.items if len(c.rules) == 1 and len(c.rules[0][1]) == 1]
        singles_text = {c.text() for c, _ in singles}
        helped = [cs for cs in self._ranked(trail, run.base_score) if cs[0].text() in singles_text and cs[1].score > run.base_score]
        refined: list[Candidate] = []
        seen_actions: set[str] = set()
        for c, _s in helped:
            guard, (act,) = c.rules[0]
            if act.name in seen_actions:
                continue
            seen_actions.add(act.name)
            for args in self._refinements(act):
                refined.append(Candidate(((guard, (Action(act.name, args, act.sets, act.default),)),), "refine"))
            if len(seen_actions) >= self.config.refine_top:
                break
        run.evaluate(refined, run.search_budget)

    def _localise(self, run: _Run, guards: Sequence[tuple[Condition, ...]]) -> None:
        """3. localise what passes (or helped most) under the guards."""
        cfg = self.config
        ranked = self._ranked(run.trail, run.base_score)
        localise = []
        for c, s in [cs for cs in ranked if not cs[0].rules[0][0]][: cfg.localise_top]:
            for g in guards[: cfg.localise_guards]:
                localise.append(Candidate(((g, c.rules[0][1]),), "localise"))
        # and the manoeuvres that helped under the guard they were screened with (a `wait` that held
        # the car where it must not stop for long) under the other guards: the screen may have stopped
        # on unguarded passes before it reached the guard where the manoeuvre belongs
        moves: list[Candidate] = []
        for c, s in ranked:
            if len(c.rules) == 1 and c.rules[0][0] and len(c.rules[0][1]) == 1 and c.rules[0][1][0].manoeuvre and s.score > run.base_score:
                if all(m.rules[0][1] != c.rules[0][1] for m in moves):
                    moves.append(c)
            if len(moves) >= cfg.localise_top:
                break
        for c in moves:
            for g in guards[: cfg.localise_guards]:
                localise.append(Candidate(((g, c.rules[0][1]),), "localise"))
        run.evaluate(localise, run.search_budget)

    def _narrow(self, run: _Run) -> None:
        """3b. narrow the guards that pass: a distance or time threshold halfway and a quarter of the
        way down (the approach's 90 m may be more than the repair needs, and a narrower guard acts
        less in other driving)."""
        narrow: list[Candidate] = []
        done: set[str] = set()
        for c, s in self._ranked(run.trail, run.base_score):
            if s.pass_rate < 1.0 or len(c.rules) != 1 or not c.rules[0][0]:
                continue
            guard, acts = c.rules[0]
            key = repr(guard)
            if key in done:
                continue
            done.add(key)
            for i, cond in enumerate(guard):
                spec = self.catalogue.condition(cond.name)
                if spec.sensed.comparison != "<=" or len(cond.args) != 1 or not isinstance(cond.args[0], (int, float)) or isinstance(cond.args[0], bool):
                    continue
                for f in (0.5, 0.75):
                    thr = _round_up(float(cond.args[0]) * f - 0.5)
                    if thr < float(cond.args[0]):
                        tighter = guard[:i] + (Condition(cond.name, (thr,), cond.negated, cond.why + f", narrowed to {_fmt(thr)}"),) + guard[i + 1 :]
                        narrow.append(Candidate(((tighter, acts),), "narrow"))
            if len(done) >= self.config.refine_top:
                break
        run.evaluate(narrow, run.search_budget)

    def _combine(self, run: _Run) -> None:
        """4. combine (when nothing passes yet): the best actions two by two in one program."""
        best = []
        names: set[str] = set()
        for c, s in self._ranked(run.trail, run.base_score):
            if len(c.rules) == 1 and len(c.rules[0][1]) == 1 and c.rules[0][1][0].name not in names:
                names.add(c.rules[0][1][0].name)
                best.append(c)
            if len(best) >= self.config.combine_top:
                break
        combos: list[Candidate] = []
        for i in range(len(best)):
            for j in range(i + 1, len(best)):
                (g1, (a1,)), (g2, (a2,)) = best[i].rules[0], best[j].rules[0]
                if g1 == g2:
                    combos.append(Candidate(((g1, (a1, a2)),), "combine"))
                else:
                    combos.append(Candidate(((g1, (a1,)), (g2, (a2,))), "combine"))
        run.evaluate(combos, run.search_budget)

    def _confirm(self, run: _Run, states: Sequence[Any], n: int) -> tuple[list[Candidate], dict[str, Any]]:
        """5. confirm the finalists on more seeds: the finalists in the order they are returned in,
        and the summaries of those confirmed."""
        cfg = self.config
        ver = run.verifier
        trail = run.trail
        # the smallest passing program first, then alternately guarded and unguarded ones, so that
        # a repair the regression suite rejects has a differently shaped runner-up
        ranked = self._ranked(trail, run.base_score)
        passing = [c for c, s in ranked if s.pass_rate == 1.0]
        rest = [c for c, s in ranked if s.pass_rate < 1.0]
        free = [c for c in passing if not any(g for g, _ in c.rules)]
        # situational repairs first: a guard acts only where it holds, so the narrower the guard on the
        # record (the share of its ticks where it holds), the less the repair touches other driving
        # (the regression suite measures that; this is the search's own estimate from the scenario)
        guarded = sorted(
            (c for c in passing if any(g for g, _ in c.rules)),
            key=lambda c: (round(max(guard_activity(self.catalogue, g, states) for g, _ in c.rules), 2), c.size, c.change),
        )
        # one candidate per guard first, then the rest: the finalists differ in where they act, and the
        # pipeline's footprint on the normal suite tells which place is the right one
        seen_guards: set[str] = set()
        firsts, seconds = [], []
        for c in guarded:
            key = repr([g for g, _ in c.rules])
            (seconds if key in seen_guards else firsts).append(c)
            seen_guards.add(key)
        mixed = firsts + seconds + free
        # when something passes, only what passes is worth the pipeline's verification
        finalists = (mixed or rest)[: max(n, cfg.confirm_top)]
        confirm = tuple(ver.seeds[: cfg.confirm_seeds]) if ver.seeds else run.seeds
        left = run.budget - run.spent()
        todo = finalists[: max(0, left // max(1, len(confirm)))] if left > 0 else []
        confirmed: dict[str, Any] = {}
        if todo:
            for c, s in zip(todo, ver.evaluate([c.text() for c in todo], confirm)):
                confirmed[c.text()] = s
        # stable: within one pass rate the order above stands
        order = sorted(
            finalists,
            key=lambda c: -(confirmed[c.text()].pass_rate if c.text() in confirmed else trail.by_text[c.text()][1].pass_rate * 0.99),
        )
        return order, confirmed

    # -- helpers
    def _screen_seeds(self, request: RepairRequest) -> tuple[int, ...]:
        seeds = list(self.verifier.seeds or (0,))
        own = None
        for key, value in request.record.meta.attributes:
            if key == "seed":
                own = int(value)
        if own is not None:
            seeds = [own] + [s for s in seeds if s != own]
        return tuple(seeds[: self.config.screen_seeds])

    def _refinements(self, act: Action) -> list[tuple[Any, ...]]:
        spec = self.catalogue.action(act.name)
        if spec is None or len(spec.params) != 1 or spec.params[0].type not in ("number", "integer") or not act.args:
            return []
        p = spec.params[0]
        best = float(act.args[0])
        d = float(act.default) if act.default is not None else best * 1.5
        out: list[tuple[Any, ...]] = []
        for f in (0.5, 0.75, 1.5, 2.0, 0.25, 3.0)[: self.config.refine_values + 2]:
            v = _nice(_clip(d + (best - d) * f, p), p.unit)
            if p.type == "integer":
                v = int(round(v))
            if abs(v - best) > 1e-9 and (act.default is None or abs(v - d) > 1e-9) and (v,) not in out:
                out.append((v,))
            if len(out) >= self.config.refine_values:
                break
        return out

    def _ranked(self, trail: _Trail, base_score: tuple[float, ...]) -> list[tuple[Candidate, Any]]:
        # passing first; among passing, small and close to the defaults; among failing, the best score
        return sorted(
            trail.items,
            key=lambda cs: (-cs[1].pass_rate, cs[0].size if cs[1].pass_rate == 1.0 else 0, cs[0].change if cs[1].pass_rate == 1.0 else 0.0, tuple(-x for x in cs[1].score)),
        )

    def _proposals(
        self, chosen: list[Candidate], trail: _Trail, confirmed: Mapping[str, Any], sit: Mapping[str, Any], base_score: Any, n: int, runs: int
    ) -> Proposals:
        import mudrive

        now = datetime.now(timezone.utc).isoformat(timespec="seconds")
        cands: list[RepairCandidate] = []
        for i, c in enumerate(chosen):
            program = mudrive.parse(c.text())
            text = mudrive.format(program)
            summary = confirmed.get(c.text()) or trail.by_text[c.text()][1]
            cands.append(
                RepairCandidate(
                    program=program,
                    text=text,
                    program_json=mudrive.to_json(program),
                    provenance=Provenance(proposer=self.name, candidate=i, attempts=1, created_utc=now),
                    rationale=self._rationale(c, summary, base_score, sit, len(trail.items)),
                )
            )
        tried = tuple(
            {
                "program": c.text(),
                "stage": c.stage,
                "size": c.size,
                "runs": s.runs,
                "pass_rate": s.pass_rate,
                "mean_robustness": s.to_dict()["mean_robustness"],
                "score": [float(x) for x in s.score],
            }
            for c, s in trail.items
        )
        return Proposals(candidates=tuple(cands), requested=n, tried=tried, runs=runs)

    def _rationale(self, c: Candidate, summary: Any, base_score: Any, sit: Mapping[str, Any], tried: int) -> str:
        parts: list[str] = [
            f"{sit['law']} broke at scene {sit['violation_index']} (t = {sit['violation_time_s']:.1f} s"
            + (f", sub-rule {sit['sub_rule']}" if sit.get("sub_rule") else "")
            + f"); the near miss was scene {sit['near_index']} (t = {sit['near_time_s']:.1f} s)."
        ]
        for guard, actions in c.rules:
            when = "Only while " + " and ".join(f"{g.text()} ({g.why})" for g in guard) if guard else "On every tick"
            what = []
            for a in actions:
                if a.sets is not None and a.args:
                    was = _fmt(a.default) if a.default is not None else "unset"
                    what.append(f"{a.text()} sets {a.sets} from {was} to {_fmt(a.args[0])}")
                else:
                    what.append(f"{a.text()} requests the manoeuvre")
            parts.append(f"{when}: " + ", ".join(what) + ".")
        parts.append(
            f"Found at the {c.stage} stage of the search ({tried} candidates tried); on the search's replays "
            f"robustness went from {_fmt(float(base_score[1]))} at the defaults to {_fmt(float(summary.score[1]))} "
            f"(mean), passing {summary.passes} of {summary.runs}."
        )
        return " ".join(parts)


def scenes_time(record: Any, k: int) -> float:
    return float(record.scenes[k].time_s)


def _index_before(record: Any, k: int, lead_s: float) -> int:
    """The first scene at most ``lead_s`` seconds before scene ``k``."""
    scenes = record.scenes
    t = scenes[k].time_s - lead_s
    j = k
    while j > 0 and scenes[j - 1].time_s >= t:
        j -= 1
    return j


def _valid(text: str, catalogue: Any) -> bool:
    import mudrive

    try:
        mudrive.check(mudrive.parse(text), catalogue=catalogue)
    except mudrive.MudriveError:
        return False
    return True

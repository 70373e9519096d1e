"""The spec-guided strategies: satisfying, violating and boundary traces of real laws.

Evidence, for every law and sub-law of the LawBreaker and PlanGuard law files of the
reference data and for the specs of the shipped scenarios:

* each strategy gives its examples under Hypothesis's default health checks, and each
  example's ρ has the promised sign, checked by the reference evaluator
  (``tests/stlrobust/reference.py``), not by the strategy;
* where no trace can have the sign (a conjunction holding an equality never has ρ > 0),
  the strategy says so, and the claim is checked on the other strategies' traces;
* a monitor with a window off by one sample is caught within 100 examples for every law
  shape, and the example it is caught on shrinks to a few round samples.

The full runs (200 examples per law and strategy) are marked slow; the default run takes
the scenario specs and a few LawBreaker laws with a bounded sample.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, find, given, settings
from hypothesis import strategies as st

import stlrobust as stl
from stlrobust import ast
from stlrobust import strategies as sts
from stlrobust.normalize import normalize
from stlrobust.results import subrules

import reference

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "src" / "fixdrive_core" / "scenarios" / "data"
SHARED = REPO.parent / "shared" / "reference" / "lawbreaker"

STRATEGIES = {
    "satisfying": (sts.satisfying_traces, lambda rho: rho > 0),
    "violating": (sts.violating_traces, lambda rho: rho <= 0),
    "boundary": (sts.boundary_traces, lambda rho: rho == 0),
}


def _rho(formula: ast.Node, trace: stl.Trace) -> float:
    signals = {name: trace[name] for name in trace.names}
    return reference.value(formula, trace.time, signals, len(trace) - 1)[0]


def _add(out: dict[str, tuple[str, stl.Spec]], name: str, spec: stl.Spec) -> None:
    out.setdefault(str(spec.kernel), (name, spec))  # the same law in several files: once


@lru_cache(maxsize=None)
def scenario_laws() -> tuple[tuple[str, stl.Spec], ...]:
    out: dict[str, tuple[str, stl.Spec]] = {}
    for path in sorted(SCENARIOS.glob("*.json")):
        spec = stl.compile(json.loads(path.read_text(encoding="utf-8"))["spec"], source_name=path.name)
        for name, law in spec.laws.items():
            _add(out, name, law)
            for sub, node in subrules(law, spec.definitions, name):
                _add(out, sub, stl.compile(node, name=sub))
    return tuple(out.values())


@lru_cache(maxsize=None)
def lawbreaker_laws() -> tuple[tuple[str, stl.Spec], ...]:
    """Every law, every sub-rule (``results.subrules``) and every named sub-formula of the
    reference law files, each distinct formula once."""
    files = sorted(SHARED.glob("test_cases/*/*.txt")) + [SHARED / "input-test.txt", SHARED / "planguard" / "law.txt"]
    out: dict[str, tuple[str, stl.Spec]] = {}
    for path in files:
        spec = stl.compile(path)
        for name, law in spec.laws.items():
            _add(out, name, law)
            for sub, node in subrules(law, spec.definitions, name):
                _add(out, sub, stl.compile(node, name=sub))
        for name, node in spec.definitions.items():
            if isinstance(node, ast.FORMULA_NODES):
                _add(out, name, stl.compile(node, name=name))
    return tuple(out.values())


@lru_cache(maxsize=None)
def law_names() -> frozenset[str]:
    """The names of the laws and sub-rules proper (not the named sub-formulas)."""
    files = sorted(SHARED.glob("test_cases/*/*.txt")) + [SHARED / "input-test.txt", SHARED / "planguard" / "law.txt"]
    out = set()
    for path in files:
        spec = stl.compile(path)
        for name, law in spec.laws.items():
            out.add(name)
            out.update(sub for sub, _ in subrules(law, spec.definitions, name))
    return frozenset(out)


def _lawbreaker_or_skip() -> tuple[tuple[str, stl.Spec], ...]:
    if not SHARED.is_dir():
        pytest.skip(f"reference data not found at {SHARED} (it sits beside the repository, not in it)")
    return lawbreaker_laws()


def _first(strategy: st.SearchStrategy) -> stl.Trace:
    """One example, generated and not shrunk."""
    out = []

    @settings(max_examples=1, phases=(Phase.generate,), database=None, deadline=None)
    @given(strategy)
    def take(trace: stl.Trace) -> None:
        out.append(trace)

    take()
    return out[0]


def _check_sign(spec: stl.Spec, strategy: str, examples: int) -> int:
    """Run ``strategy`` for ``examples`` examples under the default health checks; every
    example's reference ρ must have the promised sign. Returns how many examples ran."""
    make, promised = STRATEGIES[strategy]
    seen = []

    # the default health checks (the suite's profile suppresses too_slow; this must not)
    @settings(max_examples=examples, suppress_health_check=(), deadline=None, database=None)
    @given(make(spec))
    def run(trace: stl.Trace) -> None:
        rho = _rho(spec.kernel, trace)
        assert promised(rho), f"{strategy} trace of {spec.name} has ρ = {rho}"
        assert set(trace.names) == set(spec.signals)
        seen.append(len(trace))

    run()
    return len(seen)


def _evidence(name: str, spec: stl.Spec, strategy: str, examples: int) -> None:
    try:
        ran = _check_sign(spec, strategy, examples)
    except sts.NoTraceError as exc:
        _check_no_trace_claim(spec, strategy, exc)
        return
    assert ran == examples, f"{name}: {strategy} gave {ran} of {examples} examples"


def _check_no_trace_claim(spec: stl.Spec, strategy: str, exc: sts.NoTraceError) -> None:
    # the only claims the shipped laws give rise to: a premise holding an equality is never
    # satisfied with ρ > 0. Check it on the traces the other strategies give.
    assert strategy == "satisfying" and exc.proven, str(exc)
    assert "never has ρ > 0" in str(exc) and "==" in str(exc)
    for other in ("violating", "boundary"):
        make, _ = STRATEGIES[other]

        @settings(max_examples=50, deadline=None, database=None)
        @given(make(spec))
        def never_positive(trace: stl.Trace) -> None:
            assert _rho(spec.kernel, trace) <= 0

        never_positive()


# ----------------------------------------------------------------------- the sign promise


def _ids(items: tuple[tuple[str, stl.Spec], ...]) -> list[str]:
    return [name for name, _ in items]


@pytest.mark.parametrize("strategy", list(STRATEGIES))
@pytest.mark.parametrize("name_spec", scenario_laws(), ids=_ids(scenario_laws()))
def test_scenario_specs_bounded_sample(name_spec: tuple[str, stl.Spec], strategy: str) -> None:
    name, spec = name_spec
    _evidence(name, spec, strategy, 15)


@pytest.mark.parametrize("strategy", list(STRATEGIES))
@pytest.mark.parametrize("law", ["law47", "law51", "law38_sub1_1"])
def test_lawbreaker_laws_bounded_sample(law: str, strategy: str) -> None:
    laws = dict(_lawbreaker_or_skip())
    _evidence(law, laws[law], strategy, 15)


@pytest.mark.slow
@pytest.mark.parametrize("strategy", list(STRATEGIES))
def test_every_scenario_spec_200_examples(strategy: str) -> None:
    for name, spec in scenario_laws():
        _evidence(name, spec, strategy, 200)


@pytest.mark.slow
@pytest.mark.parametrize("strategy", list(STRATEGIES))
def test_every_lawbreaker_law_and_sub_law_200_examples(strategy: str) -> None:
    for name, spec in _lawbreaker_or_skip():
        _evidence(name, spec, strategy, 200)


def _sign_bound(node: ast.Node) -> int:
    """+1 when ρ(node) ≥ 0 on every trace, -1 when ρ(node) ≤ 0 on every trace, 0 when it can
    be either (from the equations of docs/semantics.md: `x == c` is -|x - c|, at best 0)."""
    if isinstance(node, ast.Compare):
        return -1 if node.op == "==" else (1 if node.op == "!=" else 0)
    if isinstance(node, ast.BoolConst):
        return 1 if node.value else -1
    if isinstance(node, ast.Not):
        return -_sign_bound(node.arg)
    if isinstance(node, (ast.And, ast.Or)):
        l, r = _sign_bound(node.left), _sign_bound(node.right)
        if isinstance(node, ast.And):  # a minimum is ≤ 0 if one side is, ≥ 0 if both are
            return -1 if -1 in (l, r) else (1 if l == r == 1 else 0)
        return 1 if 1 in (l, r) else (-1 if l == r == -1 else 0)
    if isinstance(node, (ast.Always, ast.Eventually)):
        return _sign_bound(node.arg)
    return 0


def test_the_premises_with_an_equality_are_reported_unsatisfiable() -> None:
    laws = _lawbreaker_or_skip()
    found = {}
    for name, spec in laws:
        try:
            _first(sts.satisfying_traces(spec))
        except sts.NoTraceError as exc:
            found[name] = str(exc)
    # exactly the named sub-formulas built from equalities (a light's colour, a turn
    # signal, a beam that must equal a code) with and, or, eventually; no law or sub-rule
    assert set(found) == {name for name, spec in laws if _sign_bound(spec.kernel) == -1}
    assert {"law38_sub1_1", "law47_sub1", "law59_sub2"} <= set(found)
    assert "`trafficLightAhead.color == 3` never has ρ > 0" in found["law38_sub1_1"]
    assert not set(found) & law_names()


# ------------------------------------------------------------- what the strategies promise


def test_the_issue_example_finds_violations_under_the_default_health_checks() -> None:
    law = stl.compile("always ((speed > 50) -> eventually[0,3] (speed < 40))")
    seen = []

    @settings(max_examples=50, suppress_health_check=(), deadline=None, database=None)
    @given(sts.violating_traces(law))
    def test_law_violation_found(trace: stl.Trace) -> None:
        assert law.robustness(trace) <= 0
        assert _rho(law.kernel, trace) <= 0
        seen.append(trace)

    test_law_violation_found()
    assert len(seen) == 50
    # values around the law's own thresholds (50, 40), not in [-5, 5]
    speeds = np.concatenate([tr["speed"] for tr in seen])
    assert (np.abs(speeds - 50) <= 1).mean() > 0.2 and (np.abs(speeds - 40) <= 1).mean() > 0.2


def test_time_stamps_make_the_windows_matter() -> None:
    law = stl.compile("always ((speed > 50) -> eventually[0,3] (speed < 40))")
    lengths, edge_hits = [], 0

    # a share of 100 examples, so a fixed draw (as the off-by-one tests below use): on random
    # draws the count sits well above 20 but its low tail comes near it (23-33 in 40 runs)
    @settings(max_examples=100, deadline=None, database=None, derandomize=True)
    @given(sts.satisfying_traces(law))
    def collect(trace: stl.Trace) -> None:
        nonlocal edge_hits
        t = trace.time
        lengths.append(t[-1] - t[0])
        # some sample sits exactly on the window's far edge (t_i + 3) of another
        edge_hits += bool(np.isin(t + 3.0, t).any())
        assert np.all(np.diff(t) > 0) and np.all(t * 8 == np.round(t * 8))  # round stamps

    collect()
    assert min(lengths) < 3.0 < max(lengths)  # traces shorter and longer than the window
    assert edge_hits > 20


def test_values_respect_the_signal_table() -> None:
    law = stl.compile("law = G((isLaneChanging & currentLane.number >= 2) -> ~PriorityNPCAhead) & G(trafficLightAhead.color == red -> F[0,2](speed < 0.5));\ntrace |= law;")
    colours = set()

    @settings(max_examples=60, deadline=None, database=None)
    @given(st.one_of(sts.satisfying_traces(law), sts.violating_traces(law)))
    def check(trace: stl.Trace) -> None:
        for name in ("isLaneChanging", "PriorityNPCAhead"):
            assert set(trace[name]) <= {0.0, 1.0}  # booleans are 0/1
        colours.update(trace["trafficLightAhead.color"].tolist())
        assert set(trace["trafficLightAhead.color"]) <= {0.0, 1.0, 2.0, 3.0, 4.0}

    check()
    assert {1.0, 3.0} <= colours  # red (the law's constant) and green (the default)


def test_boundary_traces_within_epsilon() -> None:
    law = stl.compile("always (gap_m > 2.0 or eventually[0, 1.5] (speed < 0.5))")
    exact = 0

    @settings(max_examples=80, suppress_health_check=(), deadline=None, database=None)
    @given(sts.boundary_traces(law, epsilon=0.25))
    def check(trace: stl.Trace) -> None:
        nonlocal exact
        rho = _rho(law.kernel, trace)
        assert abs(rho) <= 0.25
        exact += rho == 0

    check()
    assert exact > 0  # on the threshold itself as well as near it


@pytest.mark.parametrize(
    "text, strategy, words",
    [
        ("always (x == 1)", "satisfying", "`x == 1` never has ρ > 0"),
        ("eventually (x != 1 and not (x != 1))", "violating", None),
        ("always true", "violating", "`true` has ρ = inf"),
        ("always (x > 0) and eventually[50, 60] (x < 0)", "satisfying", "no trace of 1 to 8 samples"),
    ],
)
def test_unsatisfiable_and_valid_specs_are_reported(text: str, strategy: str, words: str | None) -> None:
    spec = stl.compile(text)
    make, promised = STRATEGIES[strategy]
    if words is None:  # possible after all: a tie makes both sides 0
        trace = _first(make(spec))
        assert promised(_rho(spec.kernel, trace))
        return
    with pytest.raises(sts.NoTraceError) as info:
        _first(make(spec))
    assert words in str(info.value)
    assert info.value.proven == ("no trace of" not in words)


def test_bad_arguments_are_refused() -> None:
    law = stl.compile("always (x > 0)")
    with pytest.raises(ValueError, match="max_size"):
        sts.satisfying_traces(law, max_size=0)
    with pytest.raises(ValueError, match="steps"):
        sts.violating_traces(law, steps=[0.0])
    with pytest.raises(ValueError, match="epsilon"):
        sts.boundary_traces(law, epsilon=-1)
    with pytest.raises(TypeError, match="Spec"):
        sts.satisfying_traces(42)


def test_formula_text_and_extra_values() -> None:
    trace = find(
        sts.satisfying_traces("always (x > 1000.5)", values=[7777.0]),
        lambda tr: 7777.0 in tr["x"],
        settings=settings(database=None, max_examples=200),
    )
    assert _rho(normalize(stl.parse("always (x > 1000.5)")), trace) > 0


# ------------------------------------------------------------- a monitor off by one sample


def broken_robustness(formula: ast.Node, trace: stl.Trace, variant: str) -> float:
    """ρ at the first sample with every bounded window off by one sample: ``short`` treats
    the closed far edge as open (t_j < t_i + b), ``long`` reads the first sample after it."""
    t = [float(x) for x in trace.time]
    n = len(t)
    signals = {name: trace[name] for name in trace.names}

    @lru_cache(maxsize=None)
    def rho(node: ast.Node, i: int) -> float:
        if isinstance(node, ast.Compare):
            return reference._atom(node, signals, i)
        if isinstance(node, ast.BoolConst):
            return math.inf if node.value else -math.inf
        if isinstance(node, ast.Not):
            return -rho(node.arg, i)
        if isinstance(node, (ast.And, ast.Or)):
            pick = min if isinstance(node, ast.And) else max
            return pick(rho(node.left, i), rho(node.right, i))
        if isinstance(node, (ast.Always, ast.Eventually)):
            a, b = (0.0, math.inf) if node.interval is None else (node.interval.lo, node.interval.hi)
            window = [j for j in range(n) if t[i] + a <= t[j] <= t[i] + b]
            if math.isfinite(b):
                if variant == "short":
                    window = [j for j in window if t[j] < t[i] + b]
                else:
                    window += [j for j in range(n) if t[j] > t[i] + b][:1]
            values = [rho(node.arg, j) for j in window]
            if isinstance(node, ast.Always):
                return min(values, default=math.inf)
            return max(values, default=-math.inf)
        raise TypeError(f"the broken monitor has no {type(node).__name__}")

    return rho(formula, 0)


def law_shape(formula: ast.Node) -> frozenset[str]:
    """The nesting of a law's temporal operators with their polarity (``+`` under an even
    number of negations, ``-`` in a premise) and the kind of window (bounded, reaching
    back before now), bounds and atoms left out: ``G(A -> F[0,2] B)`` and
    ``G(F[0,20] B | C)`` have the same shape."""
    out: set[str] = set()

    def walk(node: ast.Node, path: str, negated: bool) -> None:
        if isinstance(node, ast.Not):
            walk(node.arg, path, not negated)
            return
        if isinstance(node, (ast.Always, ast.Eventually)):
            iv = node.interval
            label = ("-" if negated else "+") + ("G" if isinstance(node, ast.Always) else "F")
            if iv is not None and math.isfinite(iv.hi):
                label += "[-a,b]" if iv.lo < 0 else "[a,b]"
            path = f"{path}/{label}"
            out.add(path)
        for child in ast.children(node):
            if not isinstance(child, ast.TERM_NODES):
                walk(child, path, negated)

    walk(formula, "", False)
    return frozenset(out)


def _bounded(shape: frozenset[str]) -> bool:
    return any("[" in chain for chain in shape)


@lru_cache(maxsize=None)
def shapes() -> dict[frozenset[str], tuple[str, stl.Spec]]:
    """One law per shape with a bounded window (the shortest), over the scenario specs and,
    when present, every LawBreaker law and sub-law."""
    laws = list(scenario_laws()) + (list(lawbreaker_laws()) if SHARED.is_dir() else [])
    out: dict[frozenset[str], tuple[str, stl.Spec]] = {}
    for name, spec in laws:
        shape = law_shape(spec.kernel)
        if _bounded(shape) and (shape not in out or len(str(spec.kernel)) < len(str(out[shape][1].kernel))):
            out[shape] = (name, spec)
    return out


def _differs(spec: stl.Spec, variant: str) -> Any:
    return lambda trace: (_rho(spec.kernel, trace) > 0) != (broken_robustness(spec.kernel, trace, variant) > 0)


def _caught(spec: stl.Spec, strategy: str, variant: str, *, shrink: bool = False) -> stl.Trace:
    """The first of at most 100 examples on which the broken monitor's verdict differs
    (shrunk when asked; unshrunk, the search costs just those examples)."""
    make, _ = STRATEGIES[strategy]
    phases = (Phase.generate, Phase.shrink) if shrink else (Phase.generate,)
    return find(
        make(spec),
        _differs(spec, variant),
        settings=settings(max_examples=100, database=None, derandomize=True, suppress_health_check=(), phases=phases),
    )


# which strategy shows which bug: a window cut short misses a witness on its far edge (a
# satisfying trace), a window one sample too long sees a witness just after it (a violation)
VARIANTS = [("short", "satisfying"), ("long", "violating")]


@pytest.mark.parametrize("variant, strategy", VARIANTS)
def test_off_by_one_monitor_caught_on_a_scenario_law(variant: str, strategy: str) -> None:
    law = dict(scenario_laws())["law53"]
    trace = _caught(law, strategy, variant, shrink=True)
    # and shrunk to something a person reads: a few samples, round stamps, values on the
    # thresholds or their ± 0.5
    assert len(trace) <= 6
    assert np.all(trace.time * 4 == np.round(trace.time * 4))
    for name in trace.names:
        assert np.all(trace[name] * 2 == np.round(trace[name] * 2)), (name, trace[name])


def _caught_by_any(spec: stl.Spec, variant: str) -> list[str]:
    """The strategies that catch the broken monitor within 100 examples each, comparing
    the three-valued sign of ρ (a monitor reports ρ; 0 and < 0 are different answers)."""
    out = []
    for strategy, (make, _) in STRATEGIES.items():
        def differs(trace: stl.Trace) -> bool:
            return np.sign(_rho(spec.kernel, trace)) != np.sign(broken_robustness(spec.kernel, trace, variant))

        try:
            find(make(spec), differs, settings=settings(
                max_examples=100, database=None, derandomize=True, suppress_health_check=(), phases=(Phase.generate,)))
        except sts.NoTraceError:
            continue
        except Exception:  # NoSuchExample: not within 100 examples
            continue
        out.append(strategy)
    return out


def _windows_seen(node: ast.Node) -> bool:
    """Whether some bounded window of ``node`` can change its ρ: not when every one lies in
    an operand that never decides its `or` (max(a, b) = a when a ≥ 0 ≥ b on every trace)
    or its `and` (min(a, b) = a when a ≤ 0 ≤ b)."""
    if isinstance(node, (ast.Always, ast.Eventually)):
        iv = node.interval
        return (iv is not None and math.isfinite(iv.hi)) or _windows_seen(node.arg)
    if isinstance(node, ast.Not):
        return _windows_seen(node.arg)
    if isinstance(node, (ast.And, ast.Or)):
        l, r = _sign_bound(node.left), _sign_bound(node.right)
        hides = 1 if isinstance(node, ast.Or) else -1
        if l == hides and r == -hides:
            return _windows_seen(node.left)
        if r == hides and l == -hides:
            return _windows_seen(node.right)
        return _windows_seen(node.left) or _windows_seen(node.right)
    return False


def test_which_laws_cannot_see_their_windows() -> None:
    # law47: the premise's negation is ≥ 0 (`not (isOverTaking == 1)`) and the consequent ≤ 0
    # (`turnSignal == 1 and ...`), so ρ = min over t of |isOverTaking - 1|, whatever the windows
    law47 = dict(lawbreaker_laws())["law47"] if SHARED.is_dir() else None
    if law47 is not None:
        assert not _windows_seen(law47.kernel)
    hidden = normalize(stl.parse("always (not (a == 1) or (b == 1 and eventually[0, 2] (c == 1)))"))
    assert not _windows_seen(hidden)
    # a consequent of either sign: its window decides ρ on some traces
    seen = normalize(stl.parse("always (not (a == 1) or eventually[0, 2] (c > 1))"))
    assert _windows_seen(seen)
    assert _windows_seen(normalize(stl.parse("always (not (a > 1) or (b == 1 and eventually[0, 2] (c == 1)))")))
    trace = stl.Trace([0, 1, 2], {"a": [1, 1, 1], "b": [1, 1, 1], "c": [0, 0, 2]})
    assert _rho(seen, trace) != broken_robustness(seen, trace, "short")
    # and where the analysis says hidden, the broken monitor agrees on the laws' own traces
    for tr in [stl.Trace([0, 1, 2], {"a": [1, 1, 1], "b": [1, 1, 1], "c": [0, 0, 1]}),
               stl.Trace([0, 1, 2], {"a": [1, 0.5, 1], "b": [1, 1, 0], "c": [1, 0, 1]})]:
        assert _rho(hidden, tr) == broken_robustness(hidden, tr, "short") == broken_robustness(hidden, tr, "long")


@pytest.mark.slow
def test_off_by_one_monitor_caught_for_every_law_shape() -> None:
    table = shapes()
    assert len(table) >= 4
    missed = set()
    for shape, (name, spec) in table.items():
        for variant in ("short", "long"):
            if not _caught_by_any(spec, variant):
                missed.add((name, variant))
    # a law none of whose windows can change its ρ (law47) shows no monitor's windows: the
    # broken one cannot be caught there by any trace, only on its sub-laws (their shapes are
    # in the table); every other law shape is caught both ways
    unseen = {(name, v) for name, spec in table.values() if not _windows_seen(spec.kernel) for v in ("short", "long")}
    assert missed <= unseen, sorted(missed - unseen)
    assert any(name.startswith("law47_") for name, _ in table.values()) or not SHARED.is_dir()


def test_the_law_shapes() -> None:
    g_f = law_shape(normalize(stl.parse("always (x > 1 -> eventually[0, 2] (y < 1))")))
    assert g_f == {"/+G", "/+G/+F[a,b]"}
    assert g_f == law_shape(normalize(stl.parse("always (eventually[0, 20] (y > 0.5) or d <= 5)")))
    premise = law_shape(normalize(stl.parse("always (eventually[0, 2] (v < 0.5) -> eventually[0, 3] (s < 0.5))")))
    assert premise == {"/+G", "/+G/-F[a,b]", "/+G/+F[a,b]"}
    assert not _bounded(law_shape(normalize(stl.parse("always (x > 1 -> y < 1)"))))


def test_operators_the_construction_does_not_read_fall_back_to_steered_filtering(monkeypatch) -> None:
    # as if `until` were an operator the construction had no rule for (a new kernel node):
    # the strategies still give traces of the right sign, drawn around the thresholds (by
    # filtering, which the docs say may filter too much for a rarely met spec)
    monkeypatch.setattr(sts, "_KNOWN", tuple(k for k in sts._KNOWN if k is not ast.Until))
    law = stl.compile("(speed < 30) until[0, 4] (gap > 12)")
    @settings(max_examples=30, deadline=None, database=None, suppress_health_check=[HealthCheck.filter_too_much])
    @given(sts.satisfying_traces(law))
    def satisfied(trace: stl.Trace) -> None:
        assert _rho(law.kernel, trace) > 0

    @settings(max_examples=30, deadline=None, database=None, suppress_health_check=[HealthCheck.filter_too_much])
    @given(sts.violating_traces(law), sts.violating_traces(law))
    def violated(trace: stl.Trace, again: stl.Trace) -> None:  # two draws, one target label
        assert _rho(law.kernel, trace) <= 0 and _rho(law.kernel, again) <= 0

    satisfied()
    violated()


def test_a_failing_example_prints_as_code_that_builds_it() -> None:
    trace = _first(sts.violating_traces("always (speed < 60)"))
    rebuilt = eval(repr(trace), {"Trace": stl.Trace})  # noqa: S307 - the repr is the API under test
    assert rebuilt == trace

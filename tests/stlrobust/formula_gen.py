"""Hypothesis strategies for STL formulas (stlrobust.ast trees) and spec text.

``formulas()`` draws trees over every formula node class (the round-trip property of the
printer needs all of them); ``kernel_formulas()`` only the kernel set. Signal names are
identifiers, dotted ones included, that are not keywords of either surface.
"""

from __future__ import annotations

import math

from hypothesis import strategies as st

from stlrobust import ast

# keywords of grammars/plain_stl.lark and grammars/lawbreaker_stl.lark
KEYWORDS = frozenset(
    "always eventually historically once next previous strong until since not and or implies iff "
    "true false abs inf G F X U H O S Y Trace EXE CreateScenario related to deg rad "
    "unless W xor rise fall sqrt exp log ln pow".split()
)

SIGNAL_NAMES = st.one_of(
    st.sampled_from(["speed", "gap_m", "x", "y1", "trafficLightAhead.color", "NPCAhead.speed", "a_b.c_d"]),
    st.from_regex(r"\A[a-z_][a-zA-Z0-9_]{0,6}(\.[a-z][a-zA-Z0-9]{0,4})?\Z", fullmatch=True),
).filter(lambda n: n not in KEYWORDS and n.split(".")[0] not in KEYWORDS)

CONSTANTS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.integers(-1000, 1000).map(float),
    st.sampled_from([math.inf, -math.inf, -0.0, 0.5, 1e-7, 2.5e20]),
)


def terms(max_leaves: int = 8) -> st.SearchStrategy[ast.Node]:
    leaves = st.one_of(CONSTANTS.map(ast.Const), SIGNAL_NAMES.map(ast.Signal))

    def extend(children: st.SearchStrategy[ast.Node]) -> st.SearchStrategy[ast.Node]:
        return st.one_of(
            st.builds(ast.Arith, st.sampled_from(["+", "-", "*", "/"]), children, children),
            st.builds(ast.Neg, children),
            st.builds(ast.Abs, children),
            st.builds(ast.Sqrt, children),
            st.builds(ast.Exp, children),
            st.builds(ast.Log, children),
            st.builds(ast.Pow, children, children),
        )

    return st.recursive(leaves, extend, max_leaves=max_leaves)


@st.composite
def intervals(draw: st.DrawFn, allow_negative: bool = True) -> ast.Interval:
    lo = draw(st.floats(-50 if allow_negative else 0, 1e4, allow_nan=False))
    hi = draw(st.one_of(st.floats(lo, lo + 1e4, allow_nan=False), st.just(math.inf)))
    return ast.Interval(lo, hi)


def atoms() -> st.SearchStrategy[ast.Node]:
    compare_ops = st.sampled_from(["<", "<=", ">", ">=", "==", "!="])
    return st.one_of(
        st.builds(ast.Compare, compare_ops, terms(4), terms(4)),
        st.builds(ast.BoolConst, st.booleans()),
    )


def formulas(max_leaves: int = 10, kernel_only: bool = False) -> st.SearchStrategy[ast.Node]:
    optional_interval = st.one_of(st.none(), intervals())

    def extend(children: st.SearchStrategy[ast.Node]) -> st.SearchStrategy[ast.Node]:
        options = [
            st.builds(ast.Not, children),
            st.builds(ast.And, children, children),
            st.builds(ast.Or, children, children),
            st.builds(ast.Always, children, optional_interval),
            st.builds(ast.Eventually, children, optional_interval),
            st.builds(ast.Historically, children, optional_interval),
            st.builds(ast.Once, children, optional_interval),
            st.builds(ast.Next, children, st.booleans()),
            st.builds(ast.Previous, children, st.booleans()),
            st.builds(ast.Until, children, children, optional_interval),
            st.builds(ast.Since, children, children, optional_interval),
        ]
        if not kernel_only:
            options += [
                st.builds(ast.Implies, children, children),
                st.builds(ast.Iff, children, children),
                st.builds(ast.Xor, children, children),
                st.builds(ast.Unless, children, children, optional_interval),
                st.builds(ast.Rise, children),
                st.builds(ast.Fall, children),
            ]
        return st.one_of(*options)

    return st.recursive(atoms(), extend, max_leaves=max_leaves)


def kernel_formulas(max_leaves: int = 10) -> st.SearchStrategy[ast.Node]:
    return formulas(max_leaves, kernel_only=True)


# ------------------------------------------------------------- LawBreaker-expressible trees

LAWBREAKER_RESERVED = KEYWORDS | {"green", "red", "yellow", "off", "forward", "left", "right"}
LAWBREAKER_NAMES = SIGNAL_NAMES.filter(lambda n: n not in LAWBREAKER_RESERVED and n.split(".")[0] not in LAWBREAKER_RESERVED)


def lawbreaker_terms(max_leaves: int = 6) -> st.SearchStrategy[ast.Node]:
    finite = st.floats(allow_nan=False, allow_infinity=False) | st.integers(-500, 500).map(float)
    leaves = st.one_of(finite.map(ast.Const), LAWBREAKER_NAMES.map(ast.Signal))

    def extend(children: st.SearchStrategy[ast.Node]) -> st.SearchStrategy[ast.Node]:
        return st.one_of(
            st.builds(ast.Arith, st.sampled_from(["+", "-", "*", "/"]), children, children),
            st.builds(ast.Neg, children),
            st.builds(ast.Sqrt, children),
            st.builds(ast.Pow, children, children),
        )

    return st.recursive(leaves, extend, max_leaves=max_leaves)


@st.composite
def bounded_intervals(draw: st.DrawFn) -> ast.Interval:
    lo = draw(st.floats(-10, 1e3, allow_nan=False))
    return ast.Interval(lo, draw(st.floats(lo, lo + 1e3, allow_nan=False)))


def lawbreaker_formulas(max_leaves: int = 10) -> st.SearchStrategy[ast.Node]:
    """Formulas the LawBreaker dialect can express (no past, iff, true/false, abs, strong next)."""
    atom = st.builds(ast.Compare, st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), lawbreaker_terms(), lawbreaker_terms())
    interval = st.one_of(st.none(), bounded_intervals())

    def extend(children: st.SearchStrategy[ast.Node]) -> st.SearchStrategy[ast.Node]:
        return st.one_of(
            st.builds(ast.Not, children),
            st.builds(ast.And, children, children),
            st.builds(ast.Or, children, children),
            st.builds(ast.Implies, children, children),
            st.builds(ast.Always, children, interval),
            st.builds(ast.Eventually, children, interval),
            st.builds(ast.Next, children),
            st.builds(ast.Until, children, children, interval),
            st.builds(ast.Rise, children),
        )

    return st.recursive(atom, extend, max_leaves=max_leaves)

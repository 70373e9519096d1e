"""Issue 17: bad arguments refused before the work, messages a user can read, and long flat
specs that compile (the defects a newcomer's run found)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import stlrobust as stl
from stlrobust.cli import app
from stlrobust.errors import StlError
from stlrobust.results import evaluate_laws

EXAMPLES = Path(stl.__file__).parent / "examples"
SPEC = EXAMPLES / "traffic_laws.txt"
TRACE = EXAMPLES / "yellow_light.csv"


def _trace(n: int = 20) -> stl.Trace:
    t = np.arange(n) * 0.1
    return stl.Trace(t, {"x": np.sin(t) * 10.0})


def test_issue_17_eval_refuses_a_nan_threshold():
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(TRACE), "--prefix", "--delta", "nan"])
    assert result.exit_code == 2 and "must not be NaN" in result.output and "none" not in result.output
    spec = stl.compile("always (x > -20)")
    with pytest.raises(StlError, match="NaN"):
        evaluate_laws(spec, _trace(), [0.0, math.nan])
    with pytest.raises(StlError, match="NaN"):
        spec.first_below(_trace(), math.nan, semantics="lawbreaker")


def test_issue_17_eval_checks_the_options_before_the_spec(tmp_path):
    # the spec does not even exist: a bad --mode must be named first, without compiling anything
    result = CliRunner().invoke(app, ["eval", str(tmp_path / "none.txt"), str(TRACE), "--prefix", "--mode", "foo"])
    assert result.exit_code == 2 and "unknown mode 'foo'" in result.output
    with pytest.raises(StlError, match="unknown mode"):
        evaluate_laws(stl.compile("always (x > -20)"), _trace(), [0.0], mode="foo")


def test_issue_17_trace_messages_print_plain_numbers():
    with pytest.raises(StlError) as err:
        stl.Trace(np.array([0.0, 0.1, 0.1]), {"x": np.zeros(3)})
    assert "(0.1)" in str(err.value) and "np.float64" not in str(err.value)
    with pytest.raises(StlError) as err:
        stl.Trace(np.array([0.0, np.inf]), {"x": np.zeros(2)})
    assert "inf" in str(err.value) and "np.float64" not in str(err.value)


def test_issue_17_a_long_flat_chain_compiles_and_means_the_minimum():
    n = 1200
    values = np.linspace(-5.0, 5.0, 7)
    spec = stl.compile(" and ".join(f"(x > {i * 0.001})" for i in range(n)))
    trace = stl.Trace(np.arange(7) * 0.1, {"x": values})
    assert spec.robustness(trace) == pytest.approx(values[0] - (n - 1) * 0.001)
    again = stl.compile(str(spec.formula))  # the printed form reads back to the same formula
    assert again.robustness(trace) == spec.robustness(trace)
    ors = stl.compile(" or ".join(f"(x > {i})" for i in range(n)))
    assert ors.robustness(trace) == pytest.approx(values[0])


def test_issue_17_short_chains_keep_their_left_nesting():
    formula = stl.parse("a > 0 and b > 0 and c > 0")
    assert isinstance(formula.left, stl.ast.And) and isinstance(formula.right, stl.ast.Compare)
    assert str(formula) == str(stl.parse(str(formula)))


def test_issue_17_a_lawbreaker_file_of_many_laws_compiles_with_every_law_named():
    n = 1200
    lines = [f"law{i} = G(speed < {i % 50 + 10});" for i in range(n)]
    lines.append("trace |= " + " & ".join(f"law{i}" for i in range(n)) + ";")
    spec = stl.compile("\n".join(lines), dialect="lawbreaker")
    assert list(spec.laws) == [f"law{i}" for i in range(n)]


@pytest.mark.slow
def test_issue_17_a_100000_conjunct_spec_compiles():
    n = 100_000
    spec = stl.compile(" and ".join(f"(x > {i})" for i in range(n)))
    trace = stl.Trace(np.array([0.0, 0.1]), {"x": np.array([1e6, 2e6])})
    assert spec.robustness(trace) == pytest.approx(1e6 - (n - 1))


def test_issue_17_excerpts_of_long_lines_are_shortened():
    text = " and ".join(f"(x > {i})" for i in range(4000)) + " and (x > )"
    with pytest.raises(StlError) as err:
        stl.compile(text, source_name="big.stl")
    rendered = str(err.value)
    assert len(rendered) < 600 and "big.stl:1:" in rendered
    line, caret = [r for r in rendered.splitlines() if "|" in r or r.strip().startswith("^")][:2]
    assert "…" in line and line.rstrip().endswith(")")
    assert line[caret.index("^")] == ")"  # the caret is under the offending token


def test_issue_17_excerpts_show_control_characters_as_one_column_each():
    with pytest.raises(StlError) as err:
        stl.compile("always (x \x1b> )", source_name="c.stl")
    assert "\x1b" not in str(err.value)

"""Every LawBreaker spec file of the reference data parses and checks, and each law's formula
is the one LawBreaker's own translation produces (booleans as b==1, distances as x<=r,
G -> always, ...).

Evidence, three ways:
* a golden file (fixtures/lawbreaker_laws.txt) with every law of every file in the canonical
  plain form and in LawBreaker's rtamt form;
* hand translations of several laws written after LawBreaker's
  ``AssertionExtraction.SingleAssertion.translate`` (and FixDrive's
  no_collision), compared token by token with ours: with parentheses dropped and ``2.0`` read as
  ``2``, since LawBreaker's text keeps the spec file's own parentheses and prints distance
  bounds as floats, and ``to_lawbreaker_rtamt`` does neither (it does not claim LawBreaker's
  exact text);
* rtamt 0.4.10 parses every rtamt form with LawBreaker's 49 variables declared, and gives the
  same robustness for ours and for the hand translation on random traces.
"""

from __future__ import annotations

import os
import random
import re
from pathlib import Path

import pytest

import stlrobust as stl
from stlrobust.dialects.lawbreaker.printer import to_lawbreaker_rtamt

GOLDEN = Path(__file__).parent / "fixtures" / "lawbreaker_laws.txt"
MONITOR_NAMES = {name: info.monitor_name for name, info in stl.LAWBREAKER_SIGNALS.items()}


def _spec_files(root: Path) -> list[Path]:
    base = root / "lawbreaker"
    files = sorted(base.glob("test_cases/*/*.txt")) + [base / "input-test.txt", base / "planguard" / "law.txt"]
    return [f for f in files if f.is_file()]


def _rel(path: Path, root: Path) -> str:
    return path.relative_to(root / "lawbreaker").as_posix()


def _golden_text(root: Path) -> str:
    groups: dict[tuple[str, str, str, str], list[str]] = {}
    for path in _spec_files(root):
        spec = stl.compile(path)
        for name, law in spec.laws.items():
            key = (name, str(law.formula), str(law.kernel), to_lawbreaker_rtamt(law.formula, MONITOR_NAMES))
            groups.setdefault(key, []).append(_rel(path, root))
    out = [
        "# Every law of every LawBreaker spec file of the reference data: its canonical plain form, its",
        "# kernel (normalised) form and LawBreaker's rtamt form. Regenerate after a deliberate change with",
        "#   STLROBUST_UPDATE_GOLDEN=1 python -m pytest tests/stlrobust/test_lawbreaker_files.py",
    ]
    for (name, plain, kernel, rtamt_form), files in sorted(groups.items()):
        out += [f"=== {name}", "files: " + ", ".join(files), f"plain: {plain}", f"kernel: {kernel}", f"rtamt: {rtamt_form}"]
    return "\n".join(out) + "\n"


def test_every_reference_spec_file_parses_and_checks(shared_reference: Path) -> None:
    files = _spec_files(shared_reference)
    assert len(files) == 16
    for path in files:
        text = path.read_text(encoding="utf-8")
        spec = stl.compile(path)
        # the laws are the conjuncts of the file's `trace |= ...` line, in order
        (assertion,) = re.findall(r"^\s*trace\s*\|=\s*(.*?);", text, re.M)
        assert list(spec.laws) == [part.strip() for part in assertion.split("&")], path
        assert spec.signals <= set(stl.LAWBREAKER_SIGNALS)
        # each law is the conjunct it names, and the whole spec their conjunction
        laws = list(spec.laws.values())
        whole = laws[0].formula
        for law in laws[1:]:
            whole = stl.ast.And(whole, law.formula)
        assert spec.formula == whole


def test_golden_translations(shared_reference: Path) -> None:
    text = _golden_text(shared_reference)
    if os.environ.get("STLROBUST_UPDATE_GOLDEN"):
        GOLDEN.write_text(text, encoding="utf-8")
    assert text == GOLDEN.read_text(encoding="utf-8")


# Written by hand the way LawBreaker's translation prints these laws: `&`->and, `|`->or,
# `~`->"not ", G->always, F->eventually, booleans `b==1`, distances `x<=r.0`, HH:MM -> hours.
HAND_TRANSLATIONS = {
    ("input-test.txt", "law62"): "(always ((not (honkingAllowed==1)) -> (not (hornOn==1))))",
    ("input-test.txt", "law45"): "(always ((speed>=speedLimitlowerLimit) and (speed<=speedLimitupperLimit)))",
    ("input-test.txt", "law50"): "(always (((PriorityNPCAhead==1) or (crosswalkAhead<=2.0)) -> (not (gear==2))))",
    ("input-test.txt", "law53"): (
        "(always (((isTrafficJam==1) and (((NPCAheadspeed<0.5) or (NPCAheadAhead<=0.5)) or (junctionAhead<=1.0)))"
        " -> (eventually[0,2] (speed<0.5))))"
    ),
    ("input-test.txt", "law57"): (
        "((always ((direction==1) -> (turnSignal==1))) and (always ((direction==2) -> (turnSignal==2))))"
    ),
    ("input-test.txt", "law46"): (
        "((always ((((direction==1) or (direction==2)) or (isTurningAround==1)) -> (speed<=30)))"
        " and (always (((((rain>=0.5) or (fog>=0.5)) or (snow>=0.5)) or (visibility<=50)) -> (speed<=30))))"
    ),
    ("planguard/law.txt", "law38"): (
        "(((always ((((((trafficLightAheadcolor==3) and ((stoplineAhead<=2.0) or (junctionAhead<=2.0)))"
        " and (not (PriorityNPCAhead==1))) and (not (PriorityPedsAhead==1))) -> (eventually[0,2] (speed>0.5)))))"
        " and (always ((((trafficLightAheadcolor==2) and (stoplineAhead<=2.0)) -> (eventually[0,2] (speed<0.5))))))"
        " and (always (((((trafficLightAheadcolor==1) and ((stoplineAhead<=2.0) or (junctionAhead<=2.0)))"
        " and (not (direction==2))) -> (eventually[0,2] (speed<0.5))) and ((((((trafficLightAheadcolor==1)"
        " and ((stoplineAhead<=2.0) or (junctionAhead<=2.0))) and (direction==2)) and (not (PriorityNPCAhead==1)))"
        " and (not (PriorityPedsAhead==1))) -> (eventually[0,2] (speed>0.5))))))"
    ),
}


# law58 = G(law58_sub1 & law58_sub2 & law58_sub3), built from its named parts as LawBreaker inlines them
_LAW58_SUB1_1 = (
    "(((not (streetLightOn==1)) and ((Time>=20.0) or (Time<=7.0))) or (((rain>=0.5) or (fog>=0.5)) or (snow>=0.5)))"
)
_LAW58_SUB1 = f"(({_LAW58_SUB1_1} and (not (NPCAheadAhead<=10.0))) -> (highBeamOn==1))"
_LAW58_SUB2 = "((NPCAheadAhead<=10.0) -> (not (highBeamOn==1)))"
_LAW58_SUB3 = "((fog>=0.5) -> ((fogLightOn==1) and (warningflashOn==1)))"
HAND_TRANSLATIONS[("input-test.txt", "law58")] = f"(always (({_LAW58_SUB1} and {_LAW58_SUB2}) and {_LAW58_SUB3}))"


def _tokens(rtamt_form: str) -> list[str]:
    """The token sequence with parentheses dropped and `2.0` written `2` (formatting only)."""
    text = re.sub(r"(\d+)\.0\b", r"\1", rtamt_form)
    return re.findall(r"[A-Za-z_][A-Za-z0-9_]*(?:\[[^\]]*\])?|<=|>=|==|!==|->|[<>+\-*/]|\d+(?:\.\d+)?", text)


@pytest.mark.parametrize(("file", "law"), sorted(HAND_TRANSLATIONS))
def test_translation_matches_lawbreakers_by_hand(shared_reference: Path, file: str, law: str) -> None:
    spec = stl.compile(shared_reference / "lawbreaker" / file)
    ours = to_lawbreaker_rtamt(spec.laws[law].formula, MONITOR_NAMES)
    assert _tokens(ours) == _tokens(HAND_TRANSLATIONS[(file, law)])


def test_fixdrive_no_collision_translates_as_in_the_notes() -> None:
    # FixDrive's no_collision: G(~NearestNPC(0.1)) becomes (always ((not NearestNPCAhead<=0.1)))
    ours = to_lawbreaker_rtamt(stl.parse("G(~NearestNPC(0.1))", dialect="lawbreaker"), MONITOR_NAMES)
    assert _tokens(ours) == _tokens("(always ((not NearestNPCAhead<=0.1)))")
    # SingleAssertion.translate: currentLane.number .+ 1 == 0 becomes (currentLanenumber+1)==0
    ours = to_lawbreaker_rtamt(stl.parse("currentLane.number .+ 1 == 0", dialect="lawbreaker"), MONITOR_NAMES)
    assert ours == "((currentLanenumber+1)==0)"


def _rtamt_robustness(formula: str, trace: dict[str, list[list[float]]]) -> list[list[float]]:
    rtamt = pytest.importorskip("rtamt")
    spec = rtamt.StlDenseTimeSpecification()
    for name in MONITOR_NAMES.values():
        spec.declare_var(name, "float")
    spec.spec = formula
    spec.parse()
    return spec.evaluate(*[[name, samples] for name, samples in trace.items()])


def _random_trace(rng: random.Random) -> dict[str, list[list[float]]]:
    n = 12
    times = [0.0]
    for _ in range(n - 1):
        times.append(times[-1] + rng.choice([0.2, 0.5, 1.0, 1.5]))
    trace = {}
    for name, info in stl.LAWBREAKER_SIGNALS.items():
        if info.kind in ("bool",):
            values = [float(rng.random() < 0.5) for _ in times]
        elif info.kind == "enum":
            values = [float(rng.randrange(4)) for _ in times]
        else:
            values = [rng.choice([0.0, 0.4, 0.5, 1.0, 2.0, 3.5, 7.0, 20.0, 35.0]) for _ in times]
        trace[info.monitor_name] = [[t, v] for t, v in zip(times, values)]
    return trace


@pytest.mark.parametrize(("file", "law"), sorted(HAND_TRANSLATIONS))
def test_rtamt_gives_the_same_robustness_for_ours_and_the_hand_translation(
    shared_reference: Path, file: str, law: str
) -> None:
    spec = stl.compile(shared_reference / "lawbreaker" / file)
    ours = to_lawbreaker_rtamt(spec.laws[law].formula, MONITOR_NAMES)
    rng = random.Random(law)
    for _ in range(3):
        trace = _random_trace(rng)
        assert _rtamt_robustness(ours, trace) == _rtamt_robustness(HAND_TRANSLATIONS[(file, law)], trace)


def test_rtamt_parses_every_translated_law(shared_reference: Path) -> None:
    rtamt = pytest.importorskip("rtamt")
    seen: set[str] = set()
    for path in _spec_files(shared_reference):
        for law in stl.compile(path).laws.values():
            form = to_lawbreaker_rtamt(law.formula, MONITOR_NAMES)
            if form in seen:
                continue
            seen.add(form)
            spec = rtamt.StlDenseTimeSpecification()
            for name in MONITOR_NAMES.values():
                spec.declare_var(name, "float")
            spec.spec = form
            spec.parse()
    assert len(seen) >= 13  # at least one form per law name; variants across files add more


def test_every_reference_law_round_trips_through_both_printers(shared_reference: Path) -> None:
    from stlrobust.dialects.lawbreaker.printer import to_lawbreaker

    for path in _spec_files(shared_reference):
        for law in stl.compile(path).laws.values():
            assert stl.parse(to_lawbreaker(law.formula), dialect="lawbreaker") == law.formula
            assert stl.parse(str(law.formula), dialect="plain") == law.formula


def test_the_rtamt_form_does_not_claim_lawbreakers_text() -> None:
    # LawBreaker's own text keeps the spec file's parentheses (`(G (x))` for `G(x)`: a
    # KuoHaoWithGeneral node) and prints distance bounds as floats; ours parenthesises each
    # node once. Same formula, different text: the printer, the CLI and the docs say so.
    from stlrobust.cli import app
    from stlrobust.dialects.lawbreaker import printer

    ours = to_lawbreaker_rtamt(stl.parse("G(stoplineAhead(2))", dialect="lawbreaker"), MONITOR_NAMES)
    assert ours == "(always (stoplineAhead<=2))"
    assert _tokens(ours) == _tokens("(always ((stoplineAhead<=2.0)))")  # LawBreaker's, by its rules
    assert "not that text" in " ".join(printer.__doc__.split())
    import typer

    (form,) = [p for p in typer.main.get_command(app).commands["check"].params if p.name == "form"]
    assert "LawBreaker's translation" not in form.help and "rtamt text with LawBreaker's variable names" in form.help

"""Finding and loading scenarios: the shipped benchmark files, the generated normal suite, user files."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from pathlib import Path

from pydantic import ValidationError

import stlrobust

from ..errors import FixdriveInputError
from .schema import Scenario
from .templates import fixed_suite, normal_suite, sampled_suite

__all__ = ["ScenarioError", "names", "shipped", "NORMAL_SUBSETS", "benchmark_names", "normal_names", "load", "load_scenario", "load_file", "parse_scenario", "check_buildable"]


class ScenarioError(FixdriveInputError):
    """A scenario that does not exist or does not validate; names the file and the JSON path."""

    def __init__(self, message: str, *, source: str = "<string>", path: str | None = None, hint: str | None = None) -> None:
        super().__init__(message, hint=hint)
        self.source = source
        self.path = path

    def __str__(self) -> str:
        where = (self.source if self.source != "<string>" else "") + (f": {self.path}" if self.path else "")
        text = f"{where.lstrip(': ')}: {self.message}" if where else self.message
        return text if not self.hint else f"{text}\nhint: {self.hint}"

    def to_dict(self) -> dict:
        return {**super().to_dict(), "source": self.source, "path": self.path}


def parse_scenario(data: object, source: str = "<string>") -> Scenario:
    """Validate JSON data as a ``Scenario``; the first error names its JSON path."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"] if not (isinstance(p, str) and p in ("straight", "four_way", "t_junction")))
        raise ScenarioError(err["msg"], source=source, path=loc or None, hint=f"{len(exc.errors())} problem(s) in total") from None


@cache
def _benchmarks() -> dict[str, Scenario]:
    out = {}
    folder = resources.files("fixdrive_core.scenarios") / "data"
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".json"):
            source = f"fixdrive_core/scenarios/data/{entry.name}"
            scen = parse_scenario(json.loads(entry.read_text(encoding="utf-8")), source)
            out[scen.name] = scen
    return out


@cache
def _normals() -> dict[str, Scenario]:
    return {s.name: s for s in normal_suite()}


def shipped(scenario: Scenario) -> bool:
    """Whether ``scenario`` is the shipped scenario of its name (benchmark or normal suite)."""
    known = _benchmarks().get(scenario.name) or _normals().get(scenario.name)
    return known is not None and known == scenario


def benchmark_names() -> tuple[str, ...]:
    return tuple(sorted(_benchmarks(), key=lambda n: (_benchmarks()[n].paper_id or n)))


NORMAL_SUBSETS = ("fixed", "sampled")


@cache
def _subset(subset: str) -> tuple[str, ...]:
    return tuple(s.name for s in (fixed_suite() if subset == "fixed" else sampled_suite()))


def normal_names(subset: str | None = None) -> tuple[str, ...]:
    """The normal suite's names: all of them, or the named subset ``"fixed"`` (the 45
    hand-picked scenarios) or ``"sampled"`` (generated from the templates)."""
    if subset is None:
        return tuple(_normals())
    if subset not in NORMAL_SUBSETS:
        raise ScenarioError(f"unknown normal subset {subset!r}", hint="one of " + ", ".join(NORMAL_SUBSETS))
    return _subset(subset)


def names() -> tuple[str, ...]:
    """Every shipped scenario: the benchmark S1–S8, then the normal suite."""
    return benchmark_names() + normal_names()


def load(name: str) -> Scenario:
    """A shipped scenario by name (``S1``…``S8`` also work), or a JSON scenario file by path."""
    bench = _benchmarks()
    if name in bench:
        return bench[name]
    for scen in bench.values():
        if scen.paper_id and scen.paper_id.lower() == name.lower():
            return scen
    normals = _normals()
    if name in normals:
        return normals[name]
    if name.endswith(".json") and Path(name).is_file():
        return load_file(name)
    if name.endswith(".json") or "/" in name or "\\" in name:  # a file name, not a scenario name
        what = "is not a file" if Path(name).exists() else "no such file"
        raise ScenarioError(f"{name}: {what}", hint="give a scenario JSON file, or a shipped scenario (`fixdrive scenarios`)")
    close = [n for n in names() if name.lower() in n.lower()][:5]
    raise ScenarioError(f"unknown scenario {name!r}", hint=("did you mean " + ", ".join(close)) if close else "`fixdrive scenarios` lists them")


def check_buildable(scenario: Scenario, source: str = "<string>") -> Scenario:
    """Build the scenario's roads and routes once, so a lane or arm that does not exist is a
    ``ScenarioError`` at load time rather than a failed run per seed."""
    # the world builder loads the simulator's numba kernels: only when a file is checked
    from ..sim.world import build_world

    try:
        build_world(scenario, 0)
    except ValueError as exc:
        raise ScenarioError(str(exc), source=source, hint="check the routes (arm, lane, movement) of the ego and the agents") from None
    return scenario


def load_file(path: str | Path) -> Scenario:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"cannot read the scenario file: {exc.strerror}", source=str(p)) from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"not JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})", source=str(p)) from None
    scenario = check_buildable(parse_scenario(data, str(p)), str(p))
    try:  # a spec that does not compile is an error of this file, not of every run
        stlrobust.compile(scenario.spec, source_name=f"{p} (spec)")
    except stlrobust.StlError as exc:
        raise ScenarioError(str(exc)) from None
    return scenario


# the package façade's name for ``load`` (``fixdrive_core.load_scenario``)
load_scenario = load

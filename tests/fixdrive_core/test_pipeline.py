"""The repair loop end to end: baseline, localise, draw, propose, verify on every seed, choose, regression check."""

from __future__ import annotations

import json

import pytest

import mudrive
from fixdrive_core import scenarios
from fixdrive_core.errors import PipelineError
from fixdrive_core.llm import LlmProposer, OpenAiClient
from fixdrive_core.pipeline import Pipeline, regression_check
from fixdrive_core.protocols import SimulationResult
from fixdrive_core.sim import BuiltinSimulator, LocalExecutor, ProgramController, simulate
from fixdrive_core.verify import Verifier, judge_record
from repair_helpers import REGRESSION_SAMPLE, s5_report, small_config  # noqa: F401 (fixture)
from test_llm import Server, ok


def test_the_search_repairs_s5_and_every_candidate_is_verified_on_every_seed(s5_report):
    rep = s5_report
    assert rep.law == "law44" and rep.baseline_pass_rate == 0.0
    assert rep.repaired and rep.pass_rate == 1.0
    assert all(c.summary.runs == 3 and {v.seed for v in c.summary.verdicts} == {0, 1, 2} for c in rep.candidates)
    # most frequently successful first
    best = max(c.summary.passes for c in rep.candidates)
    assert rep.chosen_result.summary.passes == best
    assert rep.robustness_before <= 0 < rep.robustness_after
    assert {s.name for s in rep.steps} >= {"baseline", "localise", "render", "propose", "verify", "regression"}
    assert rep.chosen_result.regression is not None and rep.chosen_result.regression.ok
    assert set(rep.images) == {"near_miss", "violation"} and all(png[:8] == b"\x89PNG\r\n\x1a\n" for png in rep.images.values())


def test_the_chosen_program_passes_when_replayed_independently(s5_report):
    scen = scenarios.load("S5")
    text = s5_report.chosen_result.candidate.text
    for seed in (0, 7):
        out = simulate(scen, seed, ProgramController(mudrive.parse(text)))
        verdict = judge_record(out.record, scen.spec, outcome=out.outcome)
        assert verdict.passed and verdict.robustness > 0, (seed, out.outcome)


def test_the_pipeline_repairs_a_record_the_simulator_wrote(tmp_path, s5_report):
    out = simulate(scenarios.load("S5"), 1)
    path = tmp_path / "s5.jsonl"
    out.record.save(path)
    with Pipeline(config=small_config(regression=False, render=False)) as pipe:
        rep = pipe.run(str(path))
    assert rep.record_seed == 1 and rep.law == "law44" and rep.pass_rate == 1.0


def test_a_record_of_no_known_scenario_cannot_be_verified():
    from fixdrive_core.scene import Record, RecordMeta

    rec = simulate(scenarios.load("S5"), 0).record
    anonymous = Record(rec.scenes, RecordMeta(source="elsewhere"))
    with pytest.raises(PipelineError, match="names no scenario"):
        Pipeline(config=small_config()).run(anonymous)


def test_a_scenario_that_breaks_nothing_is_reported_not_repaired():
    with Pipeline(config=small_config(seeds=1)) as pipe:
        rep = pipe.run("straight_40kmh_1lane")
    assert rep.law is None and rep.chosen is None and not rep.repaired and "nothing to repair" in rep.note


def test_a_regression_is_found_when_a_program_strands_the_car():
    names = REGRESSION_SAMPLE[:2]
    reg = regression_check('rule "crawl" trigger always then max_plan_speed(1) end', names, seeds=(0,))
    assert not reg.ok and any("finish rate" in r or "now violates" in r for r in reg.regressions)
    assert reg.before_metrics["finish_rate"] > reg.after_metrics["finish_rate"]
    harmless = regression_check('rule "noop" trigger always condition is_jam(true) then wait end', names, seeds=(0,))
    assert harmless.ok, harmless.regressions


def test_the_footprint_counts_the_ticks_a_program_changes_and_travel_time_its_cost():
    names = REGRESSION_SAMPLE[:2]
    slow = regression_check('rule "slow" trigger always then cruise_speed(20) end', names, seeds=(0,))
    # every planned tick runs at a lower cruise speed than the defaults': footprint 1, a slower suite
    assert slow.footprint == 1.0
    planned = [v.metrics["planned_ticks"] for v in slow.after]
    assert all(p > 0 for p in planned) and [v.metrics["decision_ticks"] for v in slow.after] == planned
    before = sum(v.metrics["duration_s"] for v in slow.before)
    after = sum(v.metrics["duration_s"] for v in slow.after)
    assert slow.travel_time_change == pytest.approx(after / before - 1) and slow.travel_time_change > 0.02
    assert slow.avg_speed_change < 0
    assert all(v.metrics["decision_ticks"] == 0 for v in slow.before)  # the defaults change nothing
    # a rule whose guard never holds on these roads changes no tick and costs no time
    idle = regression_check('rule "idle" trigger always condition is_jam(true) then cruise_speed(20) end', names, seeds=(0,))
    assert idle.footprint == 0.0 and idle.travel_time_change == 0.0
    d = slow.to_dict()
    assert d["footprint"] == 1.0 and d["travel_time_change"] == pytest.approx(slow.travel_time_change, abs=1e-6)
    assert d["after"]["footprint"] == 1.0 and d["before"]["footprint"] == 0.0 and "traction_energy_j" in d["after"]


class _CrashingSimulator:
    """A simulator plug-in that fails every run with a program (the outside world misbehaving)."""

    name = "crashing"

    def run(self, request):
        if request.program is not None:
            raise RuntimeError("the simulator lost its map")
        return BuiltinSimulator().run(request)


def test_a_crashing_simulator_fails_the_runs_not_the_pipeline():
    with Pipeline(simulator=_CrashingSimulator(), config=small_config(seeds=2, regression=False, render=False)) as pipe:
        rep = pipe.run("S8")
    assert rep.chosen is None and not rep.repaired
    assert rep.candidates == () or all(v.error and "lost its map" in v.error for c in rep.candidates for v in c.summary.verdicts)
    json.loads(rep.to_json())


class _DeadSimulator:
    name = "dead"

    def run(self, request):
        return SimulationResult(scenario="x", seed=request.seed, outcome="error", error="no licence")


def test_a_dead_simulator_is_a_pipeline_error_naming_the_stage():
    with pytest.raises(PipelineError, match="no licence") as info:
        Pipeline(simulator=_DeadSimulator(), config=small_config(seeds=2)).run("S5")
    assert info.value.stage == "baseline"


def test_a_process_pool_gives_the_same_verdicts_as_one_process():
    scen = scenarios.load("S8")
    programs = [None, 'rule "r" trigger always then borrow_lane end']
    serial = Verifier(scen, scen.spec, seeds=(0, 1)).evaluate(programs)
    pooled = Verifier(scen, scen.spec, seeds=(0, 1), executor=LocalExecutor(2)).evaluate(programs)
    for a, b in zip(serial, pooled):
        assert [(v.passed, v.outcome, v.robustness, v.laws) for v in a.verdicts] == [(v.passed, v.outcome, v.robustness, v.laws) for v in b.verdicts]


# ------------------------------------------------------------------ the LLM proposer in the same loop

FAILING = 'rule "faster" trigger always then cruise_speed(50) end'
REPAIR = 'rule "keep right" trigger always condition is_fast_lane(true) then change_lane(right, 1) end'


def test_the_llm_proposer_runs_the_loop_with_a_second_round_of_feedback(httpserver):
    j = lambda text: json.dumps(mudrive.to_json(mudrive.parse(text)))  # noqa: E731
    # round 1: an invalid answer (corrected), then a program that does not repair; round 2: a repair
    server = Server(httpserver, [ok("{not json"), ok(j(FAILING)), ok(j(REPAIR))])
    client = OpenAiClient(base_url=server.base_url, api_key="sk-test", timeout_s=10.0, max_retries=0, backoff_s=0.0)
    llm = LlmProposer(client, model="test-model", max_corrections=1, price_in_per_mtok=10.0, price_out_per_mtok=30.0)
    cfg = small_config(proposer="llm", candidates=1, seeds=2, feedback_rounds=1)
    with Pipeline(proposer=llm, config=cfg) as pipe:
        rep = pipe.run("S5")
    assert len(server.requests) == 3
    first = server.requests[0]
    assert first["tool_choice"]["type"] == "function" and first["tools"]
    assert any(part.get("type") == "image_url" for m in first["messages"] if isinstance(m.get("content"), list) for part in m["content"])
    feedback = json.dumps(server.requests[2]["messages"])
    assert "passed 0 of 2 replays" in feedback
    assert [c.verdict for c in rep.candidates] == ["fails", "passes"]
    assert rep.chosen == 1 and rep.repaired
    propose = [s for s in rep.steps if s.name.startswith("propose")]
    assert len(propose) == 2 and sum(s.prompt_tokens for s in propose) == 3 * 1500
    assert rep.to_dict()["tokens"]["prompt"] == 4500 and propose[0].cost_usd is not None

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
from fixdrive_core.records.format import save_record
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
    save_record(out.record, path)
    with Pipeline(config=small_config(regression=False, render=False)) as pipe:
        rep = pipe.run(str(path))
    assert rep.record_seed == 1 and rep.law == "law44" and rep.pass_rate == 1.0


def test_the_report_holds_pass_on_held_out_seeds_and_the_chosen_repairs_footprint(s5_report):
    rep = s5_report
    assert [v.seed for v in rep.holdout.verdicts] == [1000, 1001, 1002]
    assert rep.holdout_pass_rate == rep.holdout.pass_rate and rep.repaired == (rep.holdout_pass_rate >= 0.95)
    c = rep.chosen_result
    assert rep.scope in ("local", "global") and c.scope == rep.scope
    measured = [r for r in rep.candidates if r.regression is not None and r.regression.ok]
    # the choice: the smallest footprint among the measured candidates of the chosen scope
    assert c.footprint == min(r.footprint for r in measured if r.scope == rep.scope)
    d = rep.to_dict()
    assert d["holdout_pass_rate"] == rep.holdout_pass_rate and d["footprint"] == pytest.approx(c.footprint)
    assert all("footprint" in x and "travel_time_change" in x and "scope" in x for x in d["candidates"])


def _regression(program, footprints, durations):
    """A RegressionResult of one normal scenario over len(footprints) seeds, from run metrics."""
    from fixdrive_core.pipeline import RegressionResult
    from fixdrive_core.verify import RunVerdict

    def run(seed, ticks, duration):
        metrics = {"duration_s": duration, "avg_speed_mps": 100.0 / duration, "decision_ticks": ticks, "planned_ticks": 100, "stop_time_s": 0.0}
        return RunVerdict(seed=seed, program=program, passed=True, outcome="arrived", robustness=1.0, metrics=metrics)

    before = tuple(run(s, 0, 20.0) for s in range(len(footprints)))
    after = tuple(run(s, int(f * 100), d) for s, (f, d) in enumerate(zip(footprints, durations)))
    return RegressionResult(program, ("normal",), before, after, ())


def test_the_choice_takes_the_smallest_footprint_and_labels_a_global_repair():
    from fixdrive_core.config import PipelineConfig
    from fixdrive_core.pipeline import _choose_measured, _is_local
    from fixdrive_core.report import CandidateResult

    cfg = PipelineConfig()
    everywhere = _regression("always", [1.0, 1.0], [24.0, 24.0])  # footprint 1, +20 % travel time
    guarded = _regression("guarded", [0.05, 0.03], [20.2, 20.0])  # 4 % of the ticks, +0.5 %
    tighter = _regression("tighter", [0.02, 0.02], [20.0, 20.6])  # fewer ticks, but +1.5 %
    assert everywhere.footprint == 1.0 and everywhere.travel_time_change == pytest.approx(0.2)
    assert guarded.footprint == pytest.approx(0.04) and guarded.travel_time_change == pytest.approx(0.005)
    results = []
    for reg in (everywhere, guarded, tighter):
        r = CandidateResult(None, None, regression=reg)
        r.scope = "local" if _is_local(reg, cfg) else "global"
        results.append(r)
    assert [r.scope for r in results] == ["global", "local", "local"]
    assert _choose_measured(results, [0, 1, 2], cfg) == (2, "local")  # smallest footprint first, whatever the order
    assert _choose_measured(results, [0, 1], cfg) == (1, "local")
    assert _choose_measured(results, [0], cfg) == (0, "global")  # nothing local passes: chosen, labelled global


def test_the_judge_fails_standing_in_a_junction_and_braking_harder_than_the_defaults():
    from fixdrive_core.verify import judge_against_defaults

    defaults = {"junction_stop_time_s": 0.0, "max_decel_mps2": 2.0}
    assert judge_against_defaults({"junction_stop_time_s": 2.5, "max_decel_mps2": 3.9}, defaults) == ()
    (reason,) = judge_against_defaults({"junction_stop_time_s": 30.0, "max_decel_mps2": 2.0}, defaults)
    assert "inside a junction" in reason
    (reason,) = judge_against_defaults({"junction_stop_time_s": 0.0, "max_decel_mps2": 6.0}, defaults)
    assert "brakes at 6.0" in reason
    # braking as hard as the defaults do is no failure
    assert judge_against_defaults({"max_decel_mps2": 6.2}, {"max_decel_mps2": 6.0}) == ()


def test_a_stop_at_a_red_light_that_brakes_at_6_mps2_is_not_a_pass():
    s3 = scenarios.load("S3")
    program = 'rule "red" trigger always condition is_traffic_light(red) then stop end'
    base, rep = Verifier(s3, s3.spec, seeds=(0,)).evaluate([None, program])
    (run,) = rep.verdicts
    assert not run.passed and any("brakes at" in r for r in run.unsafe)
    assert run.metrics["max_decel_mps2"] > base.verdicts[0].metrics["max_decel_mps2"] + 0.5
    assert run.to_dict()["unsafe"] == list(run.unsafe)


def test_a_users_scenario_file_is_a_scenario_whatever_the_key_order(tmp_path):
    from fixdrive_core.pipeline import resolve_target

    scen = scenarios.load("S5").model_copy(update={"name": "my_fast_lane"})
    data = scen.model_dump(mode="json")
    # the long spec first, then the rest: "layout" and "ego" come after the first 4,000 characters
    ordered = {"spec": data.pop("spec") + "\n" * 4000, **data}
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(ordered))
    assert path.read_text().index('"layout"') > 4000
    tgt = resolve_target(str(path))
    assert tgt.record is None and tgt.scenario.name == "my_fast_lane" and tgt.scenario.layout == scen.layout


def test_a_record_of_a_users_scenario_file_replays_that_scenario(tmp_path):
    from fixdrive_core.pipeline import resolve_target
    from fixdrive_core.protocols import SimulationRequest
    from fixdrive_core.records.io import read_record

    scen = scenarios.load("S5").model_copy(update={"name": "my_fast_lane"})
    path = tmp_path / "mine.json"
    path.write_text(scen.model_dump_json())
    result = BuiltinSimulator().run(SimulationRequest(scenarios.load_file(path), 1, keep_record=True))
    save_record(result.record, tmp_path / "run.jsonl")
    tgt = resolve_target(str(tmp_path / "run.jsonl"))
    assert tgt.scenario == scenarios.load_file(path) and tgt.record is not None
    assert read_record(tmp_path / "run.jsonl").meta.scenario == "my_fast_lane"
    # a shipped scenario's record only names it
    shipped = BuiltinSimulator().run(SimulationRequest(scenarios.load("S5"), 1, keep_record=True)).record
    assert "scenario_json" not in dict(shipped.meta.attributes)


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

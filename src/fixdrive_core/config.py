"""``PipelineConfig``: every knob of the repair loop, validated (pydantic, frozen, no extras).

Units are in the names. The defaults are the README's main job: the search proposer, 20
candidates, 20 seeded repetitions, δ = 15 (the paper's threshold study), the regression
suite checked on three seeds per normal scenario, Pass measured again on 20 held-out seeds. ``SearchConfig`` is the search proposer's
budget (``docs/repair.md`` explains each number).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["SearchConfig", "PipelineConfig"]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class SearchConfig(_Frozen):
    """The budget of ``SearchProposer`` (in simulator runs and in program size).

    The search screens the catalogue's actions in rounds on ``screen_seeds`` runs (stopping
    once ``stop_after_passing`` candidates pass), refines the values of the ``refine_top``
    most promising actions, tries the guards built from the spec and the near-miss scene on
    the best ones, combines actions when no single one passes, and confirms the finalists on
    ``confirm_seeds`` runs. It never spends more than ``budget_runs`` simulator runs (cached
    repeats are free); a share is kept for the confirmation.
    """

    budget_runs: int = Field(200, ge=1, description="simulator runs the search may spend (screen, refine, guard, combine, confirm)")
    screen_seeds: int = Field(1, ge=1, le=5, description="runs per candidate while screening (the violating seed first)")
    confirm_seeds: int = Field(5, ge=1, description="runs per finalist before it is returned")
    confirm_top: int = Field(6, ge=1, description="finalists confirmed (at least the candidates asked for)")
    refine_top: int = Field(4, ge=1, description="actions whose values are refined after the screen")
    refine_values: int = Field(4, ge=1, le=12, description="extra values tried per refined action")
    localise_top: int = Field(2, ge=0, description="best unguarded candidates tried again under guards")
    localise_guards: int = Field(10, ge=1, description="guards tried per localised candidate")
    screen_guards: int = Field(4, ge=1, description="guards each manoeuvre is screened under")
    lead_s: float = Field(8.0, ge=0, description="the approach guards read the scene this long before the near miss (Apollo's 8 s trajectory)")
    max_conditions: int = Field(3, ge=0, le=6, description="conditions in one guard")
    max_actions: int = Field(2, ge=1, le=4, description="actions in one rule (combinations)")
    combine_top: int = Field(4, ge=2, description="best single actions considered for combinations")
    stop_after_passing: int = Field(3, ge=1, description="the screen stops once this many candidates pass its runs")


class PipelineConfig(_Frozen):
    """What ``Pipeline.run`` does, and how hard it tries.

    * ``candidates``: repairs asked of the proposer (the paper's 20);
    * ``seeds`` / ``first_seed``: the repetitions every candidate is verified on (the paper's
      20), seeds ``first_seed … first_seed + seeds − 1``;
    * ``delta`` / ``mode``: the near-miss threshold and prefix semantics of localisation;
    * ``law``: the law to repair (default: the earliest broken one);
    * a run **passes** when the spec holds on its record (ρ > 0) and, unless switched off,
      it neither collides (``require_no_collision``) nor ends stuck (``require_not_stuck``):
      a program that parks the car satisfies every speed law;
    * ``feedback_rounds``: extra proposer rounds fed with the verification results when no
      candidate passes every seed (the LLM's second round);
    * ``regression``: check the candidates that pass on the normal suite
      (``regression_scenarios``, default all, each on ``regression_seeds`` seeds); a repair
      regresses when a scenario gains a violation or an accident, stands in a junction,
      brakes harder or stands still far longer than at the defaults, or the finish rate
      drops. Up to ``max_regression_checks`` passing candidates are measured; the one with
      the smallest footprint (then travel-time change) is chosen. One whose footprint is
      over ``max_footprint`` or whose travel-time change is over ``max_travel_time_change``
      is chosen only when no other passes, labelled "global";
    * ``holdout_seeds`` / ``holdout_first_seed``: Pass measured again on seeds the search
      never saw (default 20 seeds from 1000; 0 switches it off);
    * ``render``: draw the two moments for the report;
    * ``simulator``: where every run is made: ``builtin`` (``fixdrive_core.sim``) or ``sumo``
      (Eclipse SUMO through libsumo, the ``sumo`` extra; ``docs/simulator.md``).
    """

    proposer: Literal["search", "llm"] = "search"
    candidates: int = Field(20, ge=1, le=200)
    seeds: int = Field(20, ge=1, le=1000)
    first_seed: int = Field(0, ge=0)
    workers: int | None = Field(None, ge=1, description="processes for simulator runs; None = this process only (the CLI defaults to the cores, at most 4)")
    delta: float = Field(15.0, ge=0)
    mode: Literal["truncated", "interval"] = "truncated"
    law: str | None = None
    require_no_collision: bool = True
    require_not_stuck: bool = True
    feedback_rounds: int = Field(1, ge=0, le=5)
    regression: bool = True
    regression_scenarios: tuple[str, ...] | None = None
    regression_seeds: int = Field(3, ge=1, le=20)
    max_regression_checks: int = Field(4, ge=1)
    max_footprint: float = Field(0.10, ge=0, le=1, description="share of normal-suite ticks a local repair may change")
    max_travel_time_change: float = Field(0.02, ge=0, description="normal-suite travel-time change a local repair may cost (share)")
    holdout_seeds: int = Field(20, ge=0, le=1000, description="held-out seeds Pass is measured on as well (0: none)")
    holdout_first_seed: int = Field(1000, ge=0)
    render: bool = True
    repaired_pass_rate: float = Field(0.95, ge=0, le=1, description="a chosen repair passing this share of the seeds (and not regressing) counts as repaired")
    search: SearchConfig = SearchConfig()
    simulator: Literal["builtin", "sumo"] = Field("builtin", description="the simulator every run is made in (sumo: the sumo extra)")

    @model_validator(mode="after")
    def _check(self) -> "PipelineConfig":
        if self.law is not None and not self.law.strip():
            raise ValueError("law must be a law name or None")
        return self

    def seed_list(self) -> tuple[int, ...]:
        return tuple(range(self.first_seed, self.first_seed + self.seeds))

    def holdout_list(self) -> tuple[int, ...]:
        """The held-out seeds, less any the verification uses."""
        used = set(self.seed_list())
        return tuple(s for s in range(self.holdout_first_seed, self.holdout_first_seed + self.holdout_seeds) if s not in used)

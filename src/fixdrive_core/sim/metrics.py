"""The FixDrive paper's trajectory metrics, per run and per suite (the paper's RQ2), and the judge's.

Per run: finished (arrived), accident (collision), average and max speed, average and max
acceleration (magnitudes), average and min obstacle distance (polygon distance to the
nearest other agent, over the ticks with any agent), stop time (ticks below 0.1 m/s, in
seconds), and the energy estimate Σ ½·m·(v²ₜ₊₁ − v²ₜ) with m = 1500 kg exactly as the paper
writes it. That sum telescopes to ½·m·(v²_end − v²_0), so ``traction_energy_j`` also
reports the sum of the positive terms only (the kinetic energy the drive train supplied);
the suite reports that one.

What the repair judge reads besides (``docs/repair.md``, "Judging a repair"): comfort as
jerk (the change of acceleration per second, average and max magnitude), the hardest
braking (``max_decel_mps2``, at the ticks the car drove at least Apollo's ``near_stop_speed``
of 0.5 m/s: the last tick into standstill is a discretisation step, not braking), the time stood still inside a junction, and the footprint
counts: ``decision_ticks`` planned ticks at which the controller's decision differed from
the Apollo 9.0 defaults, of ``planned_ticks``.
``wrong_way_s`` is the time the ego's centre spent in an opposite-direction lane while no lane
borrow was active and its lateral target lay there too (a return from a borrow is not counted).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

__all__ = ["Metrics", "SuiteMetrics", "compute_metrics", "suite_metrics", "VEHICLE_MASS_KG"]

VEHICLE_MASS_KG = 1500.0
STOPPED_MPS = 0.1


@dataclass(frozen=True, slots=True)
class Metrics:
    finished: bool
    accident: bool
    avg_speed_mps: float
    max_speed_mps: float
    avg_accel_mps2: float
    max_accel_mps2: float
    avg_obstacle_distance_m: float
    min_obstacle_distance_m: float
    stop_time_s: float
    energy_j: float
    traction_energy_j: float
    duration_s: float
    avg_jerk_mps3: float = 0.0
    max_jerk_mps3: float = 0.0
    max_decel_mps2: float = 0.0
    junction_stop_time_s: float = 0.0
    decision_ticks: int = 0
    planned_ticks: int = 0
    # seconds the ego's centre drove in an opposite-direction lane outside a lane borrow (wrong-way driving)
    wrong_way_s: float = 0.0

    def to_dict(self) -> dict[str, float | bool]:
        return asdict(self)


# Apollo's ``near_stop_speed`` (0.5 m/s): below it, just before a stop, the planner hands the last
# centimetres to control at ``near_stop_deceleration`` (-1.0 m/s², "so that control can keep up");
# the tick that takes the car from below it to standstill says nothing about how hard it braked
NEAR_STOP_SPEED_MPS = 0.5


def _max_decel(speed: np.ndarray, signed: np.ndarray) -> float:
    """The hardest braking (m/s², positive) over the ticks that began or ended at ``NEAR_STOP_SPEED_MPS`` or more."""
    n = min(len(speed), len(signed))
    if not n:
        return 0.0
    v = speed[:n]
    moving = np.maximum(v, np.concatenate([v[:1], v[:-1]])) >= NEAR_STOP_SPEED_MPS
    return float(max(0.0, -signed[:n][moving].min())) if moving.any() else 0.0


def compute_metrics(
    speed_mps: np.ndarray,
    accel_mps2: np.ndarray,
    obstacle_m: np.ndarray,
    dt_s: float,
    outcome: str,
    *,
    in_junction: np.ndarray | None = None,
    decision_ticks: int = 0,
    planned_ticks: int = 0,
    wrong_way_ticks: int = 0,
) -> Metrics:
    """One run's metrics from its per-tick speed, signed acceleration, obstacle distance and
    (optionally) whether the ego was inside a junction."""
    speed = np.asarray(speed_mps, dtype=float)
    signed = np.asarray(accel_mps2, dtype=float)
    acc = np.abs(signed)
    obs = np.asarray(obstacle_m, dtype=float)
    finite = obs[np.isfinite(obs)]
    dv2 = np.diff(speed**2)
    jerk = np.abs(np.diff(signed)) / dt_s if len(signed) > 1 else np.zeros(0)
    stopped = speed < STOPPED_MPS
    in_j = np.zeros(len(speed), dtype=bool) if in_junction is None else np.asarray(in_junction, dtype=bool)
    return Metrics(
        finished=outcome == "arrived",
        accident=outcome == "collision",
        avg_speed_mps=float(speed.mean()) if len(speed) else 0.0,
        max_speed_mps=float(speed.max()) if len(speed) else 0.0,
        avg_accel_mps2=float(acc.mean()) if len(acc) else 0.0,
        max_accel_mps2=float(acc.max()) if len(acc) else 0.0,
        avg_obstacle_distance_m=float(finite.mean()) if len(finite) else math.inf,
        min_obstacle_distance_m=float(finite.min()) if len(finite) else math.inf,
        stop_time_s=float(stopped.sum() * dt_s),
        energy_j=float(0.5 * VEHICLE_MASS_KG * dv2.sum()),
        traction_energy_j=float(0.5 * VEHICLE_MASS_KG * dv2[dv2 > 0].sum()),
        duration_s=float(max(len(speed) - 1, 0) * dt_s),
        avg_jerk_mps3=float(jerk.mean()) if len(jerk) else 0.0,
        max_jerk_mps3=float(jerk.max()) if len(jerk) else 0.0,
        max_decel_mps2=_max_decel(speed, signed),
        junction_stop_time_s=float((stopped & in_j).sum() * dt_s),
        decision_ticks=int(decision_ticks),
        planned_ticks=int(planned_ticks),
        wrong_way_s=float(wrong_way_ticks * dt_s),
    )


def _over(rule: str, of: str | None = None) -> Any:
    """A suite field: ``rule`` (a key of ``AGGREGATES``) applied to the runs' ``of`` field
    (the suite field's own name when ``None``)."""
    return field(metadata={"rule": rule, "of": of})


def _share(items: list[Metrics], of: str) -> float:
    # "decision_ticks/planned_ticks": a ratio of the totals over every run
    top, bottom = of.split("/")
    planned = sum(getattr(m, bottom) for m in items)
    return sum(getattr(m, top) for m in items) / planned if planned else 0.0


def _finite_mean(items: list[Metrics], of: str) -> float:
    # runs with no other road user in sight (an infinite average distance) do not count
    finite = [getattr(m, of) for m in items if math.isfinite(getattr(m, of))]
    return float(np.mean(finite)) if finite else math.inf


# how a suite field is made from its runs' field, and its value for an empty suite
AGGREGATES: dict[str, Callable[[list[Metrics], str], Any]] = {
    "count": lambda items, of: len(items),
    "rate": lambda items, of: sum(getattr(m, of) for m in items) / len(items) if items else 0.0,
    "number": lambda items, of: sum(getattr(m, of) for m in items),
    "total": lambda items, of: float(sum(getattr(m, of) for m in items)),
    "mean": lambda items, of: float(np.mean([getattr(m, of) for m in items])) if items else 0.0,
    "finite_mean": _finite_mean,
    "max": lambda items, of: max(getattr(m, of) for m in items) if items else 0.0,
    "min": lambda items, of: min(getattr(m, of) for m in items) if items else math.inf,
    "share": _share,
}


@dataclass(frozen=True, slots=True)
class SuiteMetrics:
    """A suite of runs: each field names how it is made from the runs' ``Metrics``."""

    runs: int = _over("count", "finished")
    finish_rate: float = _over("rate", "finished")
    accidents: int = _over("number", "accident")
    avg_speed_mps: float = _over("mean")
    max_speed_mps: float = _over("max")
    avg_accel_mps2: float = _over("mean")
    max_accel_mps2: float = _over("max")
    avg_obstacle_distance_m: float = _over("finite_mean")
    min_obstacle_distance_m: float = _over("min")
    stop_time_s: float = _over("total")
    traction_energy_j: float = _over("total")
    travel_time_s: float = _over("total", "duration_s")
    avg_jerk_mps3: float = _over("mean")
    max_jerk_mps3: float = _over("max")
    max_decel_mps2: float = _over("max")
    junction_stop_time_s: float = _over("total")
    footprint: float = _over("share", "decision_ticks/planned_ticks")

    def to_dict(self) -> dict[str, float | int]:
        return asdict(self)


def suite_metrics(runs: Iterable[Metrics]) -> SuiteMetrics:
    """Aggregate: rates and counts over runs, means of per-run averages, extremes of extremes,
    totals of stop time, traction energy and travel time (the runs' durations), and the
    footprint: decision ticks over planned ticks, over every run."""
    items = list(runs)
    return SuiteMetrics(**{f.name: AGGREGATES[f.metadata["rule"]](items, f.metadata["of"] or f.name) for f in fields(SuiteMetrics)})

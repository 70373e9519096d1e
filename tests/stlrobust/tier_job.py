"""One job run in either tier (tests/stlrobust/test_tier.py): every public evaluation of the
given specs on the given traces, values as exact hex strings. Run as a script, it reads the
cases as JSON from stdin and prints the results and whether numba was imported."""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np


def _hex(values: Any) -> list[str]:
    return [float(v).hex() for v in np.asarray(values, dtype=np.float64).ravel()]


def evaluate(cases: list[dict[str, Any]]) -> list[dict[str, Any]]:
    import stlrobust as stl

    out = []
    for case in cases:
        try:
            out.append(_evaluate_one(stl, case))
        except stl.StlError as exc:  # both tiers must refuse the same way
            out.append({"error": f"{type(exc).__name__}: {exc}"})
    return out


def _evaluate_one(stl: Any, case: dict[str, Any]) -> dict[str, Any]:
    spec = stl.compile(case["spec"], dialect=case.get("dialect", "plain"))
    t = np.array([float.fromhex(v) for v in case["time"]])
    cols = {name: np.array([float.fromhex(v) for v in vals]) for name, vals in case["columns"].items()}
    trace = stl.Trace(t, {name: cols[name] for name in spec.signals} if spec.signals else {"_": np.zeros(len(t))})
    row: dict[str, Any] = {
        "robustness": _hex([spec.robustness(trace)]),
        "signal": _hex(spec.robustness_signal(trace)),
        "prefix": _hex(spec.prefix_robustness(trace)),
        "interval": _hex(spec.prefix_robustness(trace, mode="interval")),
    }
    for mode in ("truncated", "interval"):
        mon = spec.monitor(mode=mode)
        got = [mon.update(float(t[k]), {n: float(cols[n][k]) for n in spec.signals}) for k in range(len(t))]
        row[f"online_{mode}"] = _hex(got)
        chunk = spec.monitor(mode=mode)
        row[f"many_{mode}"] = _hex(chunk.update_many(t, {n: cols[n] for n in spec.signals}))
    if case.get("past"):
        past = stl.PastMonitor(case["past"])
        row["past"] = _hex([past.update(float(t[k]), {n: float(cols[n][k]) for n in past.signals}) for k in range(len(t))])
        row["past_batch"] = _hex(past.evaluate(t, {n: cols[n] for n in past.signals}))
    return row


if __name__ == "__main__":
    result = evaluate(json.load(sys.stdin))
    json.dump({"results": result, "numba": "numba" in sys.modules}, sys.stdout)

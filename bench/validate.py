"""Validation timings; prints one JSON line per measurement.

- ``decide_<case>``: :func:`afford.validation.validate` on a 10 s series at 1 kHz (10 000
  samples, bias, 1 N noise, contact at 2 s): the whole decision from a loaded series — frame
  handling, bias and creep, onset, noise, window-median resistance, decision; target <= 5 ms.
  Cases: ``yield`` (a push that gives way), ``creep`` (1.5 N/s drift with a release, the
  iterated bias model), ``magnitude`` (no direction: |F|), ``sensor`` (wrist frame, reaction).
- ``read_csv``: :func:`afford.validation.read_series` of that series as a CSV file (parsing
  is not part of the decision target).
- ``update``: :func:`afford.validation.update_confidence` with a 100-record history.

Run: ``.venv/bin/python bench/validate.py [--repeat 50]``. ``seconds`` is the median and
``min_seconds`` the minimum of ``--repeat`` runs (noisy on a shared machine: compare minima).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from afford.validation import (
    Belief,
    Evidence,
    ForceSeries,
    read_series,
    update_confidence,
    validate,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "validation"))
from validation_synth import plan, push_series


def _time(fn, repeat: int) -> tuple[float, float]:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    bias = (12.0, -7.0, 30.0)
    cases = {
        "yield": ({"peak_n": 60.0}, plan("1b", 80.0), {}),
        "creep": (
            {"peak_n": 70.0, "onset_s": 6.6, "creep_n_per_s": (1.5, 0, 0.4), "release_s": 8.6},
            plan("1b", 80.0),
            {},
        ),
        "magnitude": ({"peak_n": 60.0}, plan("2b", 100.0, None), {}),
        "sensor": (
            {"peak_n": 60.0},
            plan("1b", 80.0),
            {"frame": "sensor", "q_world_sensor_xyzw": (0, 0, 0, 1), "sign": "reaction"},
        ),
    }
    for name, (kw, p, opts) in cases.items():
        t, f = push_series(noise_n=1.0, bias_n=bias, **kw)
        if opts.get("sign") == "reaction":
            f = -f
        series = ForceSeries.from_arrays(t, f, source="bench")
        ev = validate(series, p, **opts)
        med, lo = _time(lambda s=series, p=p, o=opts: validate(s, p, **o), args.repeat)
        print(
            json.dumps(
                {
                    "bench": f"decide_{name}",
                    "n_samples": len(series),
                    "rate_hz": 1000,
                    "seconds": round(med, 6),
                    "min_seconds": round(lo, 6),
                    "target_seconds": 0.005,
                    "decision": ev.decision,
                    "resistance_n": None if ev.value is None else round(ev.value, 3),
                }
            )
        )
    t, f = push_series(noise_n=1.0, bias_n=bias, peak_n=60.0)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.csv"
        np.savetxt(path, np.column_stack([t, f]), delimiter=",", header="t,fx,fy,fz", comments="")
        med, lo = _time(lambda: read_series(path), max(3, args.repeat // 10))
    print(
        json.dumps(
            {
                "bench": "read_csv",
                "n_samples": len(t),
                "seconds": round(med, 6),
                "min_seconds": round(lo, 6),
            }
        )
    )
    b = Belief("h")
    for k in range(100):
        b = update_confidence(
            b, Evidence("1b", ("validated", "refuted", "inconclusive")[k % 3], "x")
        )
    e = Evidence("1b", "validated", "x")
    med, lo = _time(lambda: update_confidence(b, e).confidence, args.repeat)
    print(
        json.dumps(
            {
                "bench": "update",
                "history": 100,
                "seconds": round(med, 6),
                "min_seconds": round(lo, 6),
            }
        )
    )


if __name__ == "__main__":
    main()

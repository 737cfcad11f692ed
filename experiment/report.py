"""What `afford experiment` writes: report.json, report.md, perception and force figures.

``report.json`` (``"schema": "afford.experiment/1"``)::

    {"schema", "seed", "rules", "robot": {"name", "max_push_N", "max_lift_N"}, "camera": {...},
     "corridor": {...}, "timings_s": {...},
     "scenarios": [{"name", "description", "stop_reason", "corridor_clear", "timings_s",
        "steps": [{"primitive", "hypothesis", "affordance", "action", "decision",
                   "resistance_N", "threshold_N", "confidence_before", "confidence_after",
                   "status", "oac", "outcome", "reliability", "touched", "note",
                   "trials": [{"decision", "reason", "resistance_N", "onset_s", "saturated",
                               "figure"}]}],
        "objects": [{"name", "fixed", "mass_kg", "position_before", "position_after",
                     "displacement_m", "in_corridor"}],
        "perceptions": [{"figure", "n_points", "n_primitives", "n_hypotheses", "timings_s"}]}]}

Positions come from the simulation state (metres, world frame: z up, the robot at the origin
facing +y). ``decision`` is the hypothesis' standing after its trials: ``validated`` or
``refuted`` (the belief crossed the rule file's level) or ``inconclusive``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from afford.extract import jsonable

from .loop import ScenarioRun, Step, Trial

SCHEMA = "afford.experiment/1"

__all__ = ["SCHEMA", "force_figure", "report_json", "write_report"]


def _decision(step: Step) -> str:
    status = step.belief_after.status
    return {"validated": "validated", "refuted": "refuted"}.get(status, "inconclusive")


def _threshold(step: Step) -> float | None:
    t = step.candidate.hypothesis.validation.get("threshold")
    return None if t is None else float(t)


def _onset(trial: Trial) -> float | None:
    q = getattr(trial.evidence, "quality", None)
    return getattr(q, "onset_s", None)


def force_figure(trial: Trial, step: Step, path: Path, *, title: str, limit_N: float) -> None:
    """Fig. 8-style plot: force along the push (lift) direction over time, ϑ and onset marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = trial.trace
    t = tr.t_s - tr.t_s[0]
    f = tr.along(np.asarray(trial.direction))
    fig, ax = plt.subplots(figsize=(6.0, 3.2), dpi=110)
    what = "push" if step.candidate.action == "push" else "lift (up)"
    ax.plot(t, f, lw=1.2, color="#1f77b4", label=f"wrist force along the {what}")
    thr = _threshold(step)
    if thr is not None:
        op = step.candidate.hypothesis.validation.get("op", "")
        ax.axhline(thr, color="#d62728", lw=1.0, ls="-", label=f"ϑ ({op} {thr:g} N)")
    ax.axhline(limit_N, color="0.4", lw=0.8, ls="--", label=f"robot limit {limit_N:g} N")
    onset = _onset(trial)
    if onset is not None:
        ax.axvline(onset, color="#2ca02c", lw=1.0, ls=":", label="contact onset")
    ev = trial.evidence
    if ev.value is not None:
        ax.axhline(ev.value, color="#ff7f0e", lw=0.8, ls="-.", label=f"resistance {ev.value:.1f} N")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    ax.set_title(f"{title}: {ev.decision}", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _vec(v) -> list[float]:
    return [round(float(x), 4) + 0.0 for x in np.asarray(v, dtype=float)]


def _step_json(step: Step, figures: list[str]) -> dict[str, Any]:
    h = step.candidate.hypothesis
    last = step.trials[-1].evidence if step.trials else None
    trials = []
    for trial, fig in zip(step.trials, figures, strict=True):
        ev = trial.evidence
        trials.append(
            {
                "decision": ev.decision,
                "reason": ev.reason,
                "resistance_N": ev.value,
                "onset_s": _onset(trial),
                "saturated": trial.trace.saturated,
                "figure": fig,
            }
        )
    oac = step.oac.to_json() if hasattr(step.oac, "to_json") else step.oac
    return {
        "primitive": int(step.candidate.primitive.id),
        "hypothesis": h.id,
        "affordance": h.affordance,
        "action": step.candidate.action,
        "strategy": h.validation.get("strategy"),
        "direction": _vec(step.candidate.direction),
        "decision": _decision(step) if step.trials else "inconclusive",
        "resistance_N": None if last is None else last.value,
        "threshold_N": _threshold(step),
        "confidence_before": float(step.belief_before.confidence),
        "confidence_after": float(step.belief_after.confidence),
        "status": step.belief_after.status,
        "oac": oac,
        "outcome": step.outcome,
        "reliability": step.reliability,
        "touched": step.touched,
        "contact_point": None if step.contact_m is None else _vec(step.contact_m),
        "base_placement": step.placement,
        "note": step.note,
        "trials": trials,
    }


def report_json(runs: list[ScenarioRun], files: dict[str, Any], meta: dict[str, Any]) -> dict:
    """The ``afford.experiment/1`` document (``files`` maps scenario -> figure names)."""
    scenarios = []
    for run in runs:
        w = run.world
        objs = []
        for o in run.scenario.objects:
            p0, p1 = run.positions_before[o.name], run.positions_after[o.name]
            objs.append(
                {
                    "name": o.name,
                    "fixed": o.fixed,
                    "mass_kg": o.mass_kg,
                    "position_before": _vec(p0),
                    "position_after": _vec(p1),
                    "displacement_m": round(float(np.linalg.norm(p1 - p0)), 4),
                    "in_corridor": w.in_corridor(o.name),
                }
            )
        f = files[run.scenario.name]
        perceptions = [
            {
                "figure": fig,
                "n_points": r.scene.n_valid,
                "n_primitives": len(r.primitives),
                "n_hypotheses": len(r.hypotheses),
                "timings_s": {k: round(v, 3) for k, v in r.timings_s.items()},
            }
            for r, fig in zip(run.perceptions, f["perceptions"], strict=True)
        ]
        scenarios.append(
            {
                "name": run.scenario.name,
                "description": run.scenario.description,
                "stop_reason": run.stop_reason,
                "corridor_clear": not any(w.in_corridor(o.name) for o in run.scenario.objects),
                "timings_s": {k: round(v, 3) for k, v in run.timings_s.items()},
                "steps": [
                    _step_json(s, figs) for s, figs in zip(run.steps, f["forces"], strict=True)
                ],
                "objects": objs,
                "perceptions": perceptions,
            }
        )
    return jsonable({"schema": SCHEMA, **meta, "scenarios": scenarios})


def _markdown(doc: dict) -> str:
    lines = [
        "# afford experiment",
        "",
        f"Rules `{doc['rules']}`, robot {doc['robot']['name']} (push limit "
        f"{doc['robot']['max_push_N']:g} N, lift limit {doc['robot']['max_lift_N']:g} N), "
        f"seed {doc['seed']}. Positions from the simulation state (m).",
        "",
    ]
    for s in doc["scenarios"]:
        lines += [f"## {s['name']}: {s['description']}", "",
                  f"Stopped: {s['stop_reason']}; corridor clear (simulation): "
                  f"{'yes' if s['corridor_clear'] else 'no'}.", ""]  # fmt: skip
        if s["steps"]:
            lines += ["| hypothesis | action | decision | resistance (N) | ϑ (N) | confidence | "
                      "outcome |", "|---|---|---|---|---|---|---|"]  # fmt: skip
            for st in s["steps"]:
                r = st["resistance_N"]
                lines.append(
                    f"| {st['hypothesis']} ({st['touched'] or '-'}) | {st['action']} | "
                    f"{st['decision']} | {'-' if r is None else f'{r:.1f}'} | "
                    f"{st['threshold_N']:g} | {st['confidence_before']:.2f} → "
                    f"{st['confidence_after']:.2f} | {st['outcome'] or '-'} |"
                )
            lines.append("")
        lines += ["| object | fixed | mass (kg) | before | after | moved (m) | in corridor |",
                  "|---|---|---|---|---|---|---|"]  # fmt: skip
        for o in s["objects"]:
            b = ", ".join(f"{v:.3f}" for v in o["position_before"])
            a = ", ".join(f"{v:.3f}" for v in o["position_after"])
            lines.append(
                f"| {o['name']} | {'yes' if o['fixed'] else 'no'} | {o['mass_kg']:g} | {b} | "
                f"{a} | {o['displacement_m']:.3f} | {'yes' if o['in_corridor'] else 'no'} |"
            )
        figs = [p["figure"] for p in s["perceptions"]]
        figs += [t["figure"] for st in s["steps"] for t in st["trials"]]
        lines += ["", *(f"![{Path(f).stem}]({f})" for f in figs), ""]
    return "\n".join(lines)


def write_report(runs: list[ScenarioRun], out: str | os.PathLike[str], meta: dict[str, Any],
                 *, json_path: str | os.PathLike[str] | None = None) -> dict:  # fmt: skip
    """Write figures, report.json and report.md into ``out``; returns the JSON document."""
    from afford.figures import save_primitive_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Any] = {}
    for run in runs:
        name = run.scenario.name
        pf = []
        for k, r in enumerate(run.perceptions):
            fn = f"{name}-perception-{k + 1}.png"
            save_primitive_figure(r.scene, r.labels, r.primitives, out / fn, max_points=60_000,
                                  title=f"{name}: perception {k + 1}")  # fmt: skip
            pf.append(fn)
        ff = []
        for s in run.steps:
            limit = run.robot["max_push_N" if s.candidate.action == "push" else "max_lift_N"]
            names = []
            for j, trial in enumerate(s.trials):
                fn = f"{name}-force-{s.index + 1}-{j + 1}.png"
                title = f"{name}, {s.candidate.hypothesis.id} trial {j + 1}"
                force_figure(trial, s, out / fn, title=title, limit_N=limit)
                names.append(fn)
            ff.append(names)
        files[name] = {"perceptions": pf, "forces": ff}
    doc = report_json(runs, files, meta)
    text = json.dumps(doc, indent=2)
    (out / "report.json").write_text(text + "\n")
    (out / "report.md").write_text(_markdown(doc))
    if json_path is not None:
        Path(json_path).write_text(text + "\n")
    return doc

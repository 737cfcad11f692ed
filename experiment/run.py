"""``run_experiment``: the scenarios in turn, then the report (what ``afford experiment`` calls)."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from .loop import ExperimentParams, ScenarioRun, run_scenario
from .report import write_report
from .world import (
    CORRIDOR,
    SCENARIOS,
    ExperimentInputError,
    make_scenario,
    parse_fix,
    parse_masses,
)

__all__ = ["DEFAULT_OUT", "ExperimentResult", "run_experiment", "scenario_names"]

DEFAULT_OUT = Path("experiment-out")


@dataclasses.dataclass(frozen=True, eq=False)
class ExperimentResult:
    """The runs and the ``afford.experiment/1`` document written to ``out``."""

    runs: tuple[ScenarioRun, ...]
    report: dict[str, Any]
    out: Path


def scenario_names(name: str) -> tuple[str, ...]:
    """``"all"`` -> every scenario; a known name -> itself; else ExperimentInputError."""
    if name == "all":
        return SCENARIOS
    if name not in SCENARIOS:
        raise ExperimentInputError(
            f"--scenario: unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)} or all"
        )
    return (name,)


def run_experiment(
    scenario: str = "all",
    *,
    out: str | os.PathLike[str] = DEFAULT_OUT,
    seed: int = 0,
    fix: str | Iterable[str] | None = None,
    masses: str | Mapping[str, float] | None = None,
    json_path: str | os.PathLike[str] | None = None,
    params: ExperimentParams | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> ExperimentResult:
    """Run ``scenario`` (or ``"all"``) and write the report into ``out``.

    ``fix`` ("chair,box") welds objects to the floor, ``masses`` ("box=60") changes masses; both
    apply to every scenario that has the named object. Bad names or masses raise
    `ExperimentInputError` before anything runs.
    """
    names = scenario_names(scenario)
    fixed, kg = parse_fix(fix), parse_masses(masses)
    present = {o.name for n in names for o in make_scenario(n).objects}
    for what, keys in (("--fix", fixed), ("--mass", tuple(kg))):
        missing = [k for k in keys if k not in present]
        if missing:
            raise ExperimentInputError(
                f"{what}: no object {missing[0]!r} in scenario {scenario}; "
                f"it has {', '.join(sorted(present))}"
            )
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ExperimentInputError(f"--seed: expected an integer >= 0, got {seed!r}")
    params = dataclasses.replace(params or ExperimentParams(), seed=seed)
    out = Path(out)
    if not out.parent.exists():
        raise ExperimentInputError(f"--out: {out}: its folder {out.parent} does not exist")
    if json_path is not None and not Path(json_path).parent.exists():
        raise ExperimentInputError(f"--json: {json_path}: its folder does not exist")
    runs = tuple(
        run_scenario(make_scenario(n, fix=fixed, masses=kg), params, progress=progress)
        for n in names
    )
    from afford import engine

    from .loop import _rules_path

    rules = _rules_path(params)
    robot = engine.load_rules(rules).robot
    shown = "builtin:robots/talos.aff" if params.rules is None else str(rules)
    cam = params.camera
    meta = {
        "seed": seed,
        "rules": shown,
        "robot": {"name": robot.name, **runs[0].robot},
        "camera": {
            "width_px": cam.width_px,
            "height_px": cam.height_px,
            "n_views": cam.n_views,
            "noise": "kinect",
        },
        "corridor": dataclasses.asdict(CORRIDOR),
        "fix": list(fixed),
        "masses_kg": kg,
        "timings_s": {
            k: round(sum(r.timings_s[k] for r in runs), 3)
            for k in ("perception", "perception_raycast", "validation", "execution")
        },
    }
    if progress is not None:
        progress("report", 0.0)
    doc = write_report(list(runs), out, meta, json_path=json_path)
    return ExperimentResult(runs, doc, out)

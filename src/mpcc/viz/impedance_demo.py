"""Demo: wrist critically damped, object lightly damped — with MPCC and object-only.

``python -m mpcc.viz.impedance_demo [OUT]`` takes the built-in planar scenario, asks for
``damping: {object: {ratio: 0.2}, virtual_objects: {vo1: {ratio: 1.0}}}``, step-tests
every point in MuJoCo with ``exact`` for all points (MPCC) and for the object alone, and
writes ``step-mpcc.png``, ``step-object-only.png`` and ``step-responses.json`` to OUT
(default ``mpcc-impedance-demo``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.schema import Scenario
from mpcc.simulation.step_response import point_step_responses, step_responses_to_dict
from mpcc.viz.step_response import plot_step_responses

DAMPING = {"object": {"ratio": 0.2}, "virtual_objects": {"vo1": {"ratio": 1.0}}}


def demo_scenario() -> Scenario:
    """The built-in planar scenario with the demo's damping and no joint-level damping."""
    sc = load_any_scenario("planar-collision-avoidance")
    data = sc.model_dump()
    data["simulation"] = {}
    data["damping"] = DAMPING
    return Scenario.model_validate(data)


def main(out: str = "mpcc-impedance-demo") -> dict[str, object]:
    """Run both step tests, write the plots and the JSON; return the JSON."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    sc = demo_scenario()
    report: dict[str, object] = {}
    for name, only in (("mpcc", False), ("object-only", True)):
        steps = point_step_responses(sc, "exact", object_only=only)
        what = "object alone" if only else "every point (MPCC)"
        plot_step_responses(
            steps,
            folder / f"step-{name}.png",
            f"exact, K_j and B_j for {what}: wrist vo1 asked ζ = 1, object ζ = 0.2",
        )
        report[name] = step_responses_to_dict(steps)
    (folder / "step-responses.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    main(*sys.argv[1:2])

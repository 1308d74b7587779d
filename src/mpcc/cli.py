"""The ``mpcc`` command line.

Every error a user can cause prints one line on standard error (``mpcc: error: ...``) and
exits non-zero, with nothing on standard output; ``MPCC_DEBUG=1`` shows tracebacks.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import warnings
from collections.abc import Iterator
from typing import Annotated

import typer
from rich.table import Table

from mpcc.errors import NUMERICAL_FAILURES, MethodError, MpccError, NumericalError
from mpcc.methods import METHODS
from mpcc.report.json import solution_to_json
from mpcc.report.table import console, render_solution
from mpcc.scenario.load import builtin_scenarios

app = typer.Typer(
    name="mpcc",
    help="Multi-point compliance control of dual-arm robots.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


ScenarioArg = Annotated[str, typer.Argument(help="Scenario file (YAML/JSON) or built-in name.")]
MethodOption = Annotated[
    str, typer.Option("--method", "-m", help=f"Synthesis method: {', '.join(METHODS)}.")
]


def check_methods(names: list[str]) -> None:
    """Refuse unknown method names before any work, listing the valid ones."""
    for name in names:
        if name not in METHODS:
            raise MethodError(
                f"unknown method {name!r}; methods are {', '.join(METHODS)}", field="--method"
            )


@app.command()
def solve(
    scenario: ScenarioArg,
    method: MethodOption = "exact",
    object_only: Annotated[
        bool, typer.Option("--object-only", help="Drop the virtual objects (the paper's baseline).")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    full: Annotated[bool, typer.Option("--full", help="Also print the full matrices.")] = False,
    posture: Annotated[
        float | None,
        typer.Option(
            "--posture-stiffness",
            help="exact, load-aware: stiffness of the self-motions, N·m/rad (default: task scale).",
        ),
    ] = None,
    internal: Annotated[
        float | None,
        typer.Option(
            "--internal-stiffness",
            help="exact, load-aware: stiffness of the squeeze directions, N·m/rad.",
        ),
    ] = None,
    bounds: Annotated[
        str | None,
        typer.Option("--bounds", help="diagonal: 'k_min,k_max' for every joint, N·m/rad."),
    ] = None,
    fit: Annotated[
        str | None,
        typer.Option("--fit", help="diagonal: 'closest' (default) or 'bound' (C_true ⪯ C*)."),
    ] = None,
) -> None:
    """Compute the joint stiffness for SCENARIO and compare the compliance it gives."""
    from mpcc.solve import solve as run

    check_methods([method])  # fail before any work, listing the methods
    options = _method_options(method, posture, internal, bounds, fit)
    sol = run(scenario, method, object_only=object_only, **options)
    if as_json:
        text = solution_to_json(sol)  # built completely before anything is printed
        sys.stdout.write(text + "\n")
    else:
        console().print(render_solution(sol, full=full))


@app.command()
def analyze(
    scenario: ScenarioArg,
    stiffness: Annotated[
        str,
        typer.Option(
            "--stiffness",
            "-k",
            help="K_j (N·m/rad): a JSON/YAML file (matrix, diagonal, or `mpcc solve --json` "
            "output), or inline '20' / '10,20,...' (diagonal).",
        ),
    ],
    object_only: Annotated[
        bool, typer.Option("--object-only", help="Drop the virtual objects.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    full: Annotated[bool, typer.Option("--full", help="Also print the full matrices.")] = False,
) -> None:
    """Analyse a given joint stiffness on SCENARIO: model and true compliance vs C*."""
    from mpcc.scenario.stiffness import load_stiffness
    from mpcc.solve import analyze as run

    sol = run(scenario, load_stiffness(stiffness), object_only=object_only)
    if as_json:
        text = solution_to_json(sol)
        sys.stdout.write(text + "\n")
    else:
        console().print(render_solution(sol, full=full))


def _method_options(
    method: str,
    posture: float | None,
    internal: float | None,
    bounds: str | None,
    fit: str | None,
) -> dict[str, object]:
    """Command-line method options, each checked against the method it belongs to."""
    given = {
        "--posture-stiffness": (posture, ("exact", "load-aware"), "posture_stiffness"),
        "--internal-stiffness": (internal, ("exact", "load-aware"), "internal_stiffness"),
        "--bounds": (bounds, ("diagonal",), "bounds"),
        "--fit": (fit, ("diagonal",), "fit"),
    }
    options: dict[str, object] = {}
    for flag, (value, methods, key) in given.items():
        if value is None:
            continue
        if method not in methods:
            raise MethodError(f"applies to method {' or '.join(methods)}, not {method}", field=flag)
        if flag == "--bounds":
            try:
                lo, hi = (float(x) for x in str(value).split(","))
            except ValueError:
                raise MethodError(f"must be 'k_min,k_max', got {value!r}", field=flag) from None
            if not (0 < lo <= hi < float("inf")):
                raise MethodError(f"needs 0 < k_min <= k_max, got {value!r}", field=flag)
            options[key] = (lo, hi)
            continue
        options[key] = value
    return options


@app.command()
def compare(
    scenario: ScenarioArg,
    methods: Annotated[
        list[str] | None,
        typer.Option("--method", "-m", help="Methods to compare (repeat; default: all)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Every method, with and without the virtual objects: errors against C*, K_j
    conditioning, free modes, and each point's displacement under the declared load."""
    from mpcc.compare import compare as run
    from mpcc.report.compare import comparison_to_json, render_comparison

    check_methods(methods or [])
    result = run(scenario, methods or None)
    if as_json:
        text = comparison_to_json(result)
        sys.stdout.write(text + "\n")
    else:
        console().print(render_comparison(result))


@app.command()
def close(
    scenario: ScenarioArg,
    out: Annotated[str, typer.Option("--out", "-o", help="The YAML file to write.")],
) -> None:
    """Close SCENARIO's chain within the joint limits (finding q where it is omitted) and
    write the scenario with that q."""
    from mpcc.report.closed_scenario import close_scenario, summary_lines, write_closed

    closed = close_scenario(scenario)
    path = write_closed(closed, out)
    for line in summary_lines(closed):
        print(line)
    print(f"wrote {path}")


@app.command()
def scenarios() -> None:
    """List the built-in scenarios (their names work wherever a file path does)."""
    t = Table(title="Built-in scenarios", title_justify="left")
    t.add_column("name")
    t.add_column("description")
    for name, desc in builtin_scenarios().items():
        t.add_row(name, desc)
    console().print(t)


@app.command()
def robots(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON list.")] = False,
) -> None:
    """List the built-in robot names (a scenario's urdf: NAME), their arms and tip frames."""
    from mpcc.report.robots import robots_table, robots_to_json
    from mpcc.scenario.robots import robot_catalogue

    entries = robot_catalogue()
    if as_json:
        sys.stdout.write(robots_to_json(entries) + "\n")
    else:
        console().print(robots_table(entries))


def _parse_load(text: str, dim: int) -> list[float]:
    """``fx,fy,m`` (planar, ``dim`` 3) or ``fx,fy,fz,mx,my,mz`` (spatial, 6) as floats
    (N, N·m); an error on ``--load`` otherwise."""
    from mpcc.simulation.config import SimulationError
    from mpcc.simulation.loads import parse_wrench

    try:
        values = [float(x) for x in text.replace(" ", "").split(",")]
    except ValueError:
        values = []
    form = {3: "fx,fy,m (a planar scenario)", 6: "fx,fy,fz,mx,my,mz (a spatial scenario)"}[dim]
    if len(values) != dim or not all(v == v and abs(v) != float("inf") for v in values):
        raise SimulationError(f"must be {dim} finite numbers {form}, got {text!r}", field="--load")
    parse_wrench(values, "--load", dim)  # and of plausible magnitude
    return values


@app.command()
def simulate(
    scenario: ScenarioArg,
    method: MethodOption = "exact",
    object_only: Annotated[
        bool, typer.Option("--object-only", help="K_j for the object alone (the paper's baseline).")
    ] = False,
    load: Annotated[
        str | None,
        typer.Option(
            "--load",
            help="Wrench on the object 'fx,fy,m' (planar) or 'fx,fy,fz,mx,my,mz' (spatial), "
            "N and N·m, at its origin (axes: --load-frame); overrides the scenario's load on "
            "the object.",
        ),
    ] = None,
    load_frame: Annotated[
        str,
        typer.Option(
            "--load-frame",
            help="Axes of --load: 'world' (default) or 'body' (the object's axes at t = 0, "
            "a dead load).",
        ),
    ] = "world",
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated time, s (default: auto).")
    ] = None,
    timestep: Annotated[
        float | None, typer.Option("--timestep", help="Time step, s (default: from stiffness).")
    ] = None,
    recompute: Annotated[
        float | None,
        typer.Option(
            "--recompute-stiffness",
            help="Re-solve K_j at the current posture every this many s (default: fixed).",
        ),
    ] = None,
    step_response: Annotated[
        bool,
        typer.Option(
            "--step-response",
            help="Also step-test every controlled point (measured, predicted, desired "
            "natural frequency, damping ratio, overshoot, settling time).",
        ),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Simulate SCENARIO in MuJoCo under the servo τ = K_j (θ(0) − θ) − B_j θ̇ (exit 3 if
    the run diverges)."""
    import json

    from mpcc.report.sim_table import render_simulation
    from mpcc.scenario.load import load_scenario
    from mpcc.simulation import simulate as run
    from mpcc.simulation.config import SimulationError

    check_methods([method])
    sc = load_scenario(scenario)
    settings: dict[str, object] = {}
    if load_frame not in ("world", "body"):
        raise SimulationError(f"must be world or body, got {load_frame!r}", field="--load-frame")
    if load is not None:
        settings["load"] = {"object": _parse_load(load, sc.task_dim), "frame": load_frame}
    for key, value in (("duration", duration), ("timestep", timestep)):
        if value is not None:
            settings[key] = value
    if recompute is not None:
        settings["recompute_stiffness"] = recompute
    result = run(sc, method, object_only=object_only, settings=settings)
    steps = None
    if step_response:
        from mpcc.simulation.step_response import step_lines, step_report

        steps = step_report(sc, method, object_only)
    if as_json:
        out = result.to_dict() if steps is None else {**result.to_dict(), "step_response": steps}
        text = json.dumps(out, indent=2, allow_nan=False)
        sys.stdout.write(text + "\n")
    else:
        console().print(render_simulation(result))
        for line in step_lines(steps or {}):
            console().print(line)
    if result.diverged:
        from mpcc.simulation.config import SimulationDivergedError

        raise SimulationDivergedError(f"the simulation diverged: {result.failure}")


@app.command()
def demo(
    scenario: Annotated[
        str,
        typer.Argument(
            help="A built-in name or a file: planar (the paper's experiment, default) or "
            "spatial (e.g. baxter-wall: Fig. 1 in 3-D)."
        ),
    ] = "planar-collision-avoidance",
    out: Annotated[
        str | None,
        typer.Option(
            "--out", "-o", help="Directory for plots, results.json, report.md (default: mpcc-demo)."
        ),
    ] = None,
    duration: Annotated[
        float | None,
        typer.Option("--duration", help="Simulated time of each run, s (default 20)."),
    ] = None,
    sweep: Annotated[
        bool,
        typer.Option("--sweep/--no-sweep", help="Planar: also run the load sweep (linearity)."),
    ] = True,
    methods: Annotated[
        list[str] | None,
        typer.Option(
            "--method",
            "-m",
            help="Methods to compare (repeat; default: paper and load-aware planar, paper, "
            "exact and load-aware spatial).",
        ),
    ] = None,
    extra: Annotated[
        bool,
        typer.Option(
            "--extra/--no-extra",
            help="Planar: also run exact and exact with K_j recomputed (extra runs).",
        ),
    ] = True,
) -> None:
    """Simulate MPCC against object-only control for several methods, with plots and a
    report: the paper's collision-avoidance experiment (section 4), or a spatial scenario
    such as baxter-wall (gravity on, wall clearance, 3-D views)."""
    from mpcc.demo import run_demo
    from mpcc.scenario.load import load_any_scenario
    from mpcc.scenario.spatial import SpatialScenario

    check_methods(methods or [])
    if duration is not None and duration <= 0:
        raise MethodError(f"must be positive, got {duration}", field="--duration")
    sc = load_any_scenario(scenario)
    if isinstance(sc, SpatialScenario):
        from mpcc.demo_spatial import run_spatial_demo

        run_spatial_demo(
            sc,
            out or "mpcc-demo",
            duration=duration or 20.0,
            methods=methods or None,
        )
        return
    run_demo(
        out or "mpcc-demo",
        scenario=scenario,
        duration=duration or 20.0,
        methods=methods or None,
        extra=None if extra else [],
        sweep=sweep,
    )


@app.command()
def view(
    scenario: ScenarioArg,
    out: Annotated[str, typer.Option("--out", "-o", help="The HTML file to write.")],
    method: MethodOption = "exact",
    force: Annotated[
        float, typer.Option("--force", help="Force of the compliance ellipsoids, N.")
    ] = 10.0,
    magnify: Annotated[
        float | None,
        typer.Option("--magnify", help="Their magnification (default: stated on the page)."),
    ] = None,
) -> None:
    """Write a 3-D view of a spatial SCENARIO (one offline HTML file): arms, object,
    grasps, virtual objects and each point's compliance ellipsoid, desired and realised."""
    from mpcc.viz.view3d_page import write_view

    check_methods([method])
    page = write_view(scenario, out, method=method, force=force, magnify=magnify)
    print(f"wrote {page.path} (ellipsoids: {page.force:g} N, ×{page.magnify:g})")


@app.command()
def bench(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    quick: Annotated[
        bool, typer.Option("--quick", help="A short run (for tests: the numbers mean nothing).")
    ] = False,
    only: Annotated[
        str,
        typer.Option(
            "--only",
            help="Comma-separated parts: tick, batch, sim, scaling, spatial, sweep, gfo.",
        ),
    ] = "tick,batch,sim,scaling,spatial,sweep,gfo",
) -> None:
    """Benchmark the real-time controller: control tick against a Pinocchio Jacobian call,
    batched compliance, simulation overhead, scaling (see benchmarks/README.md)."""
    from mpcc.bench import PARTS
    from mpcc.bench import main as bench_main

    parts = [p for p in only.split(",") if p]
    bad = [p for p in parts if p not in PARTS]
    if bad or not parts:
        raise MpccError(
            f"unknown parts {', '.join(bad) or '(none)'}; parts are {', '.join(PARTS)}",
            field="--only",
        )
    flags = (["--json"] if as_json else []) + (["--quick"] if quick else [])
    code = bench_main([*flags, "--only", ",".join(parts)])
    if code:
        raise typer.Exit(code)


@app.command("sweep")
def sweep_command(
    spec: Annotated[str, typer.Argument(help="Sweep spec (YAML/JSON) or built-in name.")],
    out: Annotated[str, typer.Option("--out", help="Results directory (resumed if it exists).")],
    workers: Annotated[
        int | None, typer.Option("--workers", help="Start a local Dask cluster of N processes.")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Address of a running Dask scheduler.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON summary.")] = False,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the maps.")] = True,
) -> None:
    """Sweep a scenario over object poses and C* scalings into DIR/samples.parquet
    (docs/sweeps.md)."""
    import json

    from mpcc.sweep.runner import atlas

    summary, maps = atlas(spec, out, workers=workers, scheduler=scheduler, plots=plots)
    if as_json:
        keys = ("samples", "failed", "postures_per_s", "workers", "store")
        sys.stdout.write(json.dumps({k: getattr(summary, k) for k in keys}) + "\n")
    else:
        console().print(
            f"{summary.samples} samples ({summary.failed} not closed, {summary.computed} "
            f"computed at {summary.postures_per_s:.0f}/s) in {summary.store}"
            + "".join(f"\n  {p}" for p in maps)
        )


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _usage_message(exc: Exception) -> str:
    """A command-line usage error as ``<option or argument>: <problem>``, one line."""
    message = _one_line(exc.format_message())  # type: ignore[attr-defined]
    ctx = getattr(exc, "ctx", None)
    kind = type(exc).__name__
    option = getattr(exc, "option_name", None)
    if kind == "NoSuchOption" and option:
        names = [n for p in ctx.command.params for n in p.opts if n.startswith("--")] if ctx else []
        valid = f"; options are {', '.join([*names, '--help'])}" if ctx else ""
        return f"{option}: no such option{valid}"
    if option:  # "Option '--method' requires an argument."
        problem = re.sub(r"^Option '[^']*'\s*", "", message).rstrip(".")
        return f"{option}: {problem}"
    param = getattr(exc, "param", None)
    if kind == "MissingParameter" and param is not None:
        name = param.opts[0] if param.opts and param.opts[0].startswith("-") else param.name
        return f"{str(name).upper() if not str(name).startswith('-') else name}: required, missing"
    extra = re.match(r"Got unexpected extra arguments?(?:\(s\))? \((.*)\)", message)
    if extra:
        return f"{extra.group(1)}: unexpected extra argument"
    if message.startswith("No such command") and ctx is not None:
        name = message.removeprefix("No such command").strip(" .'\"")
        commands = ", ".join(getattr(ctx.command, "commands", {}) or [])
        return f"{name}: no such command; commands are {commands}"
    return message


@contextlib.contextmanager
def quiet_numpy(debug: bool) -> Iterator[None]:
    """Keep NumPy's RuntimeWarnings (overflow, invalid value) off the user's screen: with
    ``debug`` they show as usual; otherwise one line says how many there were."""
    if debug:
        yield
        return
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        yield
    numeric = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    for w in caught:  # any other warning shows as it would have
        if not issubclass(w.category, RuntimeWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    if numeric:
        first = _one_line(str(numeric[0].message))
        more = f" and {len(numeric) - 1} more" if len(numeric) > 1 else ""
        print(
            f"mpcc: warning: numerical warning {first!r}{more} during the computation: the "
            "numbers above may be inaccurate; check the scenario's magnitudes "
            "(MPCC_DEBUG=1 shows where)",
            file=sys.stderr,
        )


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mpcc`` command; returns the exit status."""
    debug = bool(os.environ.get("MPCC_DEBUG"))
    try:
        # Without standalone mode, typer returns the exit code of ``raise typer.Exit(n)``.
        with quiet_numpy(debug):
            code = app(args=argv, prog_name="mpcc", standalone_mode=False)
    except NUMERICAL_FAILURES as exc:  # one that no stage named: still one line
        if debug:
            raise
        print(f"mpcc: error: {_one_line(str(NumericalError(str(exc))))}", file=sys.stderr)
        return NumericalError.exit_code
    except MpccError as exc:
        if debug:
            raise
        print(f"mpcc: error: {_one_line(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("mpcc: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        # Typer's own exceptions (its click may be vendored): usage errors, exit, abort.
        kind = type(exc).__name__
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
            message = _usage_message(exc)
            if message:  # empty when no arguments were given and help was shown
                print(f"mpcc: error: {message}", file=sys.stderr)
            return int(exc.exit_code) or 2
        if kind == "Exit":
            return int(getattr(exc, "exit_code", 0) or 0)
        if kind == "Abort":
            print("mpcc: interrupted", file=sys.stderr)
            return 130
        if debug:  # a bug: still one line, with a way to see more
            raise
        print(
            f"mpcc: internal error: {type(exc).__name__}: {_one_line(str(exc))} "
            "(set MPCC_DEBUG=1 for a traceback)",
            file=sys.stderr,
        )
        return 70
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())

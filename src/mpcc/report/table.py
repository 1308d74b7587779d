"""Human-readable tables of a :class:`mpcc.Solution` (rich)."""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Console, Group
from rich.table import Table
from rich.text import Text

from mpcc.solve import Solution


def _short(v: object) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _g(x: float) -> str:
    return f"{x:.4g}"


def _err(x: float) -> Text:
    style = "green" if x < 1e-6 else ("yellow" if x < 0.1 else "red")
    return Text(f"{100 * x:.3g} %", style=style)


def compliance_units(sol: Solution) -> list[str]:
    return [u + "/" + ("N" if u == "m" else "(N·m)") for u in sol.task.units]


def diagonal_table(sol: Solution) -> Table:
    """C*, the paper's model compliance and the true compliance, diagonal entries."""
    t = Table(title="Compliance at the controlled points (diagonal entries)", title_justify="left")
    columns = (
        "point",
        "coord",
        "unit",
        "C* desired",
        "C_model (eq. 50)",
        "error",
        "C_true",
        "error",
    )
    for col in columns:
        t.add_column(col, justify="right" if col not in ("point", "coord", "unit") else "left")
    l = sol.task.dim
    units = compliance_units(sol)
    for i, p in enumerate(sol.points):
        for k in range(l):
            a = i * l + k
            c_star = sol.C_star[a, a]
            c_mod = sol.C_model[a, a]
            row: list[str | Text] = [p if k == 0 else "", sol.task.labels[k], units[k], _g(c_star)]
            row += [_g(c_mod), _err(abs(c_mod - c_star) / c_star) if c_star else Text("-")]
            C_pts = sol.C_points
            if C_pts is None:
                row += [Text("unbounded", style="red"), Text("-")]
            else:
                c_t = C_pts[a, a]
                mark = "" if sol.true.C is not None else " †"
                row += [_g(c_t) + mark, _err(abs(c_t - c_star) / c_star) if c_star else Text("-")]
            t.add_row(*row, end_section=k == l - 1)
    if sol.true.C is None and sol.true.C_stiff is not None:
        t.caption = (
            "† over the resisted motions only: the free motions leave the points still, "
            "but the posture drifts along them"
        )
        t.caption_justify = "left"
    return t


def block_table(sol: Solution) -> Table:
    """Relative Frobenius error of each diagonal block and of the whole matrix."""
    t = Table(title="Relative error ‖C − C*‖_F / ‖C*‖_F per block", title_justify="left")
    t.add_column("block")
    t.add_column("model (eq. 50)", justify="right")
    t.add_column("true closed chain", justify="right")
    true = {e.name: e.relative_error for e in sol.true_errors}
    for e in sol.model_errors:
        t_err = _err(true[e.name]) if true else Text("unbounded", style="red")
        t.add_row(e.name, _err(e.relative_error), t_err)
    return t


def stiffness_table(sol: Solution, labels: list[str]) -> Table:
    """K_j as a matrix, N·m/rad."""
    t = Table(title="Joint stiffness K_j (N·m/rad)", title_justify="left")
    t.add_column("")
    for name in labels:
        t.add_column(name, justify="right")
    tiny = 1e-9 * np.abs(sol.K_j).max()
    for name, row in zip(labels, sol.K_j, strict=True):
        t.add_row(name, *[f"{x:.3g}" if abs(x) > tiny else "0" for x in row])
    return t


def matrix_table(title: str, a: np.ndarray, labels: list[str]) -> Table:
    t = Table(title=title, title_justify="left")
    t.add_column("")
    for name in labels:
        t.add_column(name, justify="right")
    for name, row in zip(labels, a, strict=True):
        t.add_row(name, *[f"{x:.3g}" for x in row])
    return t


def summary_lines(sol: Solution) -> Text:
    eig = np.linalg.eigvalsh(sol.K_j)
    out = Text()
    out.append(f"scenario {sol.scenario}   method {sol.method}   ")
    out.append("object only\n" if sol.object_only else f"points {', '.join(sol.points)}\n")
    out.append(
        f"K_j eigenvalues: min {eig[0]:.4g}, max {eig[-1]:.4g} N·m/rad; "
        f"zero-stiffness modes of the closed chain: {sol.true.zero_stiffness_modes}\n"
    )
    short = {  # lists of numbers or records belong in --json, not in one summary line
        k: v
        for k, v in sol.synthesis.details.items()
        if not isinstance(v, list | dict)
        or (isinstance(v, list) and len(v) <= 3 and not any(isinstance(x, dict) for x in v))
    }
    if short:
        out.append("   ".join(f"{k}: {_short(v)}" for k, v in short.items()) + "\n")
    report = sol.contacts
    for c in report.entries or []:
        out.append(contact_line(c) + "\n")
    for w in [*sol.warnings, *([report.warning] if report.warning else [])]:
        out.append(f"warning: {w}\n", style="yellow")
    return out


def contact_line(c: dict[str, Any]) -> str:
    """One contact's forces under the load and the friction they use, in one line."""
    mu, use, torsion = c["required_friction"], c["friction_usage"], c["torsional_moment"]
    line = (
        f"under the load, {c['grasp']} ({c['contact']}): "
        f"normal force {c['normal_force']:.4g} N, tangential {c['tangential_force']:.4g} N"
    )
    if mu is not None:
        line += f", needs friction coefficient >= {mu:.3g}"
    if use is not None:
        line += f" ({100 * use:.3g} % of mu = {c['friction']:.3g})"
    if torsion is not None:
        line += f", torsion {torsion:.3g} N·m"
        if c["torsional_usage"] is not None:
            line += f" ({100 * c['torsional_usage']:.3g} % of its limit)"
    return line


def torque_table(sol: Solution) -> Table | None:
    """Each joint's torque under the load against its effort limit (spatial scenarios)."""
    jt = sol.joint_torques
    if jt is None:
        return None
    title = (
        f"Joint torques under the load and gravity, at the {jt.where} (contact forces: {jt.split})"
    )
    t = Table(title=title, title_justify="left")
    for col in ("joint", "torque N·m", "effort limit N·m", "|torque| / limit"):
        t.add_column(col, justify="left" if col == "joint" else "right")
    for name, tau, lim, r in zip(jt.joints, jt.torque, jt.limit, jt.ratio, strict=True):
        over = np.isfinite(lim) and r > 1.0
        t.add_row(
            name,
            f"{tau:.4g}",
            f"{lim:.4g}" if np.isfinite(lim) else "none",
            (f"{100 * r:.3g} %" if np.isfinite(lim) else "-") + (" over" if over else ""),
            style="red" if over else None,
        )
    return t


def locked_line(sol: Solution) -> Text:
    """The URDF joints locked out of the chains, with their values (spatial)."""
    if not sol.locked:
        return Text()
    values = ", ".join(f"{k} = {v:.6g}" for k, v in sol.locked.items())
    return Text(f"locked joints (rad or m): {values}\n")


def render_solution(sol: Solution, full: bool = False) -> Group:
    """Everything ``mpcc solve`` prints without ``--json``."""
    parts: list[Text | Table] = [
        summary_lines(sol),
        diagonal_table(sol),
        block_table(sol),
        stiffness_table(sol, sol.joints),
    ]
    torques = torque_table(sol)
    if torques is not None:
        parts += [torques, locked_line(sol)]
    if full:
        coords = [f"{p}.{c}" for p in sol.points for c in sol.task.labels]
        parts.append(matrix_table("C* (desired)", sol.C_star, coords))
        parts.append(matrix_table("C_model (the paper's eq. 50)", sol.C_model, coords))
        if sol.true.C is not None:
            parts.append(matrix_table("C_true (closed chain)", sol.true.C, coords))
    return Group(*parts)


def console() -> Console:
    """A console wide enough for a 14-joint stiffness matrix when output is piped."""
    c = Console()
    return c if c.is_terminal else Console(width=220)

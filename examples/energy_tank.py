"""A stiffness that changes in time pumps energy in; the energy tank keeps the servo passive.

The planar scenario of the paper in MuJoCo, `mpcc.Controller` in the loop at 1 kHz, lightly
damped (every closed-chain mode at ζ = 0.05). A 50 ms tap of 2 N on the box sets the chain
ringing; meanwhile the desired stiffness of every point is modulated,
K*(t) = (1 + h sin 2ω_p t) K*₀ (C* scaled by 1/(1 + h sin 2ω_p t)), at twice the natural
frequency ω_p of one closed-chain mode: parametric pumping, as a child pumps a swing. K_j
scales with K* exactly, so that mode obeys Mathieu's equation
x'' + 2ζω_p x' + ω_p²(1 + h sin 2ω_p t) x = 0, which grows for h > ~4ζ.

* **plain** (`set_tank("account")`: τ as without any account): the chain's mechanical energy
  E (kinetic + the servo's spring ½ eᵀK e, e = q_ref − q) grows far beyond the work W the
  tap did, at the rate Floquet theory gives for that Mathieu equation;
* **tank** (`set_tank("on")`): a stiffness change is applied while the tank holds the
  energy it injects; E + T stays below T(0) + W at every tick.

Run: ``python examples/energy_tank.py`` (writes energy_tank.png).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import matplotlib
import mujoco
import numpy as np
import scipy.integrate

import mpcc
from mpcc.simulation import MjLayout, build_model
from mpcc.simulation.dynamics import modes

matplotlib.use("Agg")
import matplotlib.pyplot as plt

SCENARIO = "planar-collision-avoidance"
DAMPING_RATIO = 0.05  # ζ of every closed-chain mode (the controller's modal B_j)
DEPTH = 0.5  # h: K* swings between 0.5 and 1.5 times the scenario's
MODE = 4  # the pumped mode (ascending frequency; the fifth, 4.9 Hz on this scenario)
TAP = np.array([0.0, -2.0, 0.0])  # on the box: fx, fy (N), moment (N·m), world axes
TAP_TIME = 0.05  # s
TICK = 1e-3  # s, the control period
SUBSTEPS = 2  # MuJoCo steps per tick (time step 0.5 ms)
C_EVERY = 4  # ticks between two set_compliance calls (C* updated at 250 Hz)
TANK = 2e-3  # J: T(0) = T_max
DURATION = 2.5  # s


class Run(NamedTuple):
    """One run, sampled at every tick (right after the controller's update), SI units."""

    t: np.ndarray
    """Time, s."""
    energy: np.ndarray
    """E: kinetic + the servo's spring energy ½ eᵀ K_servo e, J."""
    work: np.ndarray
    """W: work the tap did on the box, J."""
    tank: np.ndarray
    """T: the tank's level, J (NaN for the plain run)."""
    injected: np.ndarray
    """Energy the applied stiffness changes injected (the controller's account), J."""
    dissipated: np.ndarray
    """Energy the servo's damping removed (the controller's account), J."""
    limited: np.ndarray
    """Ticks so far at which the tank applied only part of the change."""


class Demo(NamedTuple):
    plain: Run
    tank: Run
    mode_hz: float
    """The pumped mode's natural frequency, Hz."""
    mode_damping: float
    """Its damping ratio in MuJoCo (B_j on the mode shape)."""
    floquet_rate: float
    """Energy growth rate of the mode's Mathieu equation, 1/s (2 ln|λ_max| / period)."""
    measured_rate: float
    """The plain run's energy growth rate, 1/s (log-linear fit over 0.8–2.0 s)."""
    plot: Path | None


def pumped_mode(
    ctl: mpcc.Controller, model: mujoco.MjModel, layout: MjLayout
) -> tuple[float, float]:
    """ω (rad/s) and ζ of mode MODE at q_ref, from MuJoCo's inertia and constraints."""
    data = mujoco.MjData(model)
    m = modes(model, data, layout, ctl.K_j)
    phi = m.N @ m.Phi[:, MODE]  # M-normalised, in MuJoCo dofs
    b = float(phi[layout.arm_dof] @ ctl.B_j @ phi[layout.arm_dof])
    w = float(m.omega[MODE])
    return w, b / (2.0 * w)


def floquet_rate(omega: float, zeta: float, h: float) -> float:
    """Energy growth rate, 1/s, of x'' + 2ζωx' + ω²(1 + h sin 2ωt)x = 0 (monodromy over
    one period π/ω, integrated to 1e-11)."""

    def f(t: float, y: np.ndarray) -> list[float]:
        return [y[1], -2 * zeta * omega * y[1] - omega**2 * (1 + h * np.sin(2 * omega * t)) * y[0]]

    period = np.pi / omega
    cols = [
        scipy.integrate.solve_ivp(f, (0, period), y0, rtol=1e-11, atol=1e-13).y[:, -1]
        for y0 in ([1.0, 0.0], [0.0, 1.0])
    ]
    lam = np.abs(np.linalg.eigvals(np.column_stack(cols))).max()
    return float(2.0 * np.log(lam) / period)


def run(tank: bool, omega: float, duration: float = DURATION) -> Run:
    """The tapped, pumped chain with the plain servo (``tank`` False) or the tank on."""
    scenario = mpcc.load_scenario(SCENARIO)
    ctl = mpcc.Controller.from_scenario(scenario, method="exact", damping_ratio=DAMPING_RATIO)
    ctl.set_tank("on" if tank else "account", initial_energy=TANK, max_energy=TANK)
    C0 = ctl.C_star
    model, layout = build_model(scenario, ctl.q_ref, timestep=TICK / SUBSTEPS, solref_time=2e-3)
    data = mujoco.MjData(model)
    n = round(duration / TICK)
    rows = np.zeros((n, 7))
    work = 0.0
    for k in range(n):
        t = k * TICK
        if k % C_EVERY == 0:
            ctl.set_compliance(C0 / (1.0 + DEPTH * np.sin(2.0 * omega * t)))
        mujoco.mj_forward(model, data)  # data.energy at this state
        q = data.qpos[layout.arm_qpos]
        tau = ctl.update(q, data.qvel[layout.arm_dof])
        e = ctl.q_ref - q
        spring = 0.5 * float(e @ ctl.K_servo @ e)  # the stiffness τ uses from now on
        acc = ctl.energy  # the tank after this tick's fill and draw
        rows[k] = (
            t,
            data.energy[1] + spring,
            work,
            acc.tank,
            acc.injected,
            acc.dissipated,
            acc.limited_ticks,
        )
        force = TAP if t < TAP_TIME else np.zeros(3)
        for _ in range(SUBSTEPS):
            data.qfrc_applied[layout.arm_dof] = tau  # N·m, held over the tick
            data.qfrc_applied[layout.object_dof] = force
            x0 = data.qpos[layout.object_qpos].copy()
            mujoco.mj_step(model, data)
            work += float(force @ (data.qpos[layout.object_qpos] - x0))  # constant force
    return Run(*rows.T)


def growth_rate(r: Run, start: float = 0.8, stop: float = 2.0) -> float:
    """Slope of ln E over [start, stop] s (least squares), 1/s."""
    w = (r.t >= start) & (r.t <= stop)
    return float(np.polyfit(r.t[w], np.log(r.energy[w]), 1)[0])


def plot(demo: Demo, path: Path) -> Path:
    """Energies of both runs and the tank's level over time (PNG)."""
    p, q = demo.plain, demo.tank
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    a.semilogy(p.t, p.energy, label="plain: E (kinetic + spring)")
    a.semilogy(q.t, q.energy, label="tank: E")
    a.semilogy(q.t, q.energy + q.tank, label="tank: E + T")
    a.semilogy(q.t, TANK + q.work, "k--", label="passive bound T(0) + W")
    a.semilogy(p.t, p.work, "k:", label="W, the tap's work")
    a.set_ylabel("energy (J)")
    a.set_ylim(1e-5, None)
    a.legend(loc="upper left", fontsize=8)
    a.set_title(
        f"K* pumped at 2 × {demo.mode_hz:.2f} Hz, depth {DEPTH}: plain grows at "
        f"{demo.measured_rate:.2f} 1/s (Floquet {demo.floquet_rate:.2f} 1/s)",
        fontsize=9,
    )
    b.plot(q.t, q.tank * 1e3, label="tank level T")
    b.plot(q.t, q.energy * 1e3, label="E (tank run)")
    b.plot(q.t, (q.energy + q.tank) * 1e3, label="E + T")
    b.plot(q.t, (TANK + q.work) * 1e3, "k--", label="T(0) + W")
    b.set_xlabel("time (s)")
    b.set_ylabel("energy (mJ)")
    b.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(out: Path | None = Path("energy_tank.png"), duration: float = DURATION) -> Demo:
    """Both runs, the Floquet prediction and the plot (``out``; None: no plot)."""
    scenario = mpcc.load_scenario(SCENARIO)
    ctl = mpcc.Controller.from_scenario(scenario, method="exact", damping_ratio=DAMPING_RATIO)
    model, layout = build_model(scenario, ctl.q_ref, timestep=TICK / SUBSTEPS, solref_time=2e-3)
    omega, zeta = pumped_mode(ctl, model, layout)
    plain, tank = run(False, omega, duration), run(True, omega, duration)
    demo = Demo(
        plain,
        tank,
        omega / (2 * np.pi),
        zeta,
        floquet_rate(omega, zeta, DEPTH),
        growth_rate(plain),
        None,
    )
    if out is not None:
        demo = demo._replace(plot=plot(demo, out))
    excess = float(np.max((tank.energy + tank.tank - TANK - tank.work)[1:]))  # after t = 0
    print(
        f"mode {demo.mode_hz:.3f} Hz, ζ = {zeta:.4f}; "
        f"work of the tap {plain.work[-1] * 1e3:.3f} mJ\n"
        f"plain: E({plain.t[-1]:.1f} s) = {plain.energy[-1]:.4g} J, "
        f"max {plain.energy.max():.4g} J; "
        f"injected {plain.injected[-1]:.4g} J, dissipated {plain.dissipated[-1]:.4g} J; "
        f"growth {demo.measured_rate:.3f} 1/s (Floquet {demo.floquet_rate:.3f} 1/s)\n"
        f"tank:  max E = {tank.energy.max() * 1e3:.4g} mJ, max(E + T − T(0) − W) after "
        f"t = 0: {excess * 1e3:.4g} mJ; injected {tank.injected[-1] * 1e3:.4g} mJ, "
        f"first limited at {tank.t[np.argmax(np.diff(tank.limited) > 0)]:.3f} s"
    )
    return demo


if __name__ == "__main__":
    main()

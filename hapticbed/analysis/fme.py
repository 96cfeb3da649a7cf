"""Force manipulability ellipse (Kwon & Song Sec. 2.2, eqs. 1-2, Fig. 2).

tau = J(q)^T F, so the handle force for a joint torque tau is F = J^-T tau; with
||tau||_2 = tau_max the forces form an ellipse whose semi-axes are tau_max / sigma_i(J):
the smallest force the device can give in *every* direction is F_min = tau_max / sigma_max(J)
and the largest (in its best direction) F_max = tau_max / sigma_min(J). For the coaxial
rhombus five-bar (hapticbed.devices.fivebar) F_min = tau_max / (L sqrt(1 + |cos(q2 - q1)|)).
Computed over a grid of the paper's workspace (x -190..190 mm, y 90..320 mm) for the motors
(22.2 N m at the joint: 4.44 N m x 5:1) and the brakes (40 N m x 5:1 at the joint).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hapticbed.analysis import figure
from hapticbed.devices.fivebar import LINK_M

WORKSPACE_M = ((-0.19, 0.19), (0.09, 0.32))  # Kwon & Song Sec. 2.1
MOTOR_JOINT_N_M = 4.44 * 5.0
BRAKE_JOINT_N_M = 40.0 * 5.0


def ik(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised fivebar.inverse_kinematics (working branch q1 < q2)."""
    r = np.hypot(x, y)
    phi = np.arctan2(y, x)
    half = np.arccos(np.clip(r / (2 * LINK_M), -1.0, 1.0))
    return phi - half, phi + half


def jacobian(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """(..., 2, 2) J of the rhombus five-bar."""
    return LINK_M * np.stack([np.stack([-np.sin(q1), -np.sin(q2)], -1),
                              np.stack([np.cos(q1), np.cos(q2)], -1)], -2)


def force_range(x: np.ndarray, y: np.ndarray, tau_max: float) -> tuple[np.ndarray, np.ndarray]:
    """(F_min, F_max) in N at handle positions (x, y) for ||tau|| = tau_max."""
    sv = np.linalg.svd(jacobian(*ik(x, y)), compute_uv=False)
    return tau_max / sv[..., 0], tau_max / sv[..., 1]


def ellipse(x: float, y: float, tau_max: float, n: int = 72) -> np.ndarray:
    """(n, 2) points F = J^-T [cos phi, sin phi] tau_max (the FME at one position)."""
    j = jacobian(*ik(np.array(x), np.array(y)))
    phi = np.linspace(0, 2 * np.pi, n)
    tau = tau_max * np.stack([np.cos(phi), np.sin(phi)], 0)
    return np.linalg.solve(j.T, tau).T


def grid(step_m: float = 0.01):
    (x0, x1), (y0, y1) = WORKSPACE_M
    xs = np.arange(x0, x1 + 1e-9, step_m)
    ys = np.arange(y0, y1 + 1e-9, step_m)
    return np.meshgrid(xs, ys)


def table(step_m: float = 0.01) -> dict[str, dict[str, float]]:
    x, y = grid(step_m)
    out = {}
    for name, tau in (("motor", MOTOR_JOINT_N_M), ("brake", BRAKE_JOINT_N_M)):
        fmin, fmax = force_range(x, y, tau)
        out[name] = {"joint_torque_n_m": tau, "min_force_n": float(fmin.min()),
                     "max_of_min_force_n": float(fmin.max()), "max_force_n": float(fmax.max())}
    return out


def plot(path: Path, step_m: float = 0.01) -> Path:
    plt = figure.pyplot()

    x, y = grid(step_m)
    fmin, _ = force_range(x, y, MOTOR_JOINT_N_M)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    cs = ax.contourf(x * 1e3, y * 1e3, fmin, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="F_min, motors (N)")
    scale = 0.25  # mm of plot per N
    for px, py in [(-0.15, 0.12), (0.0, 0.12), (0.15, 0.12), (-0.12, 0.25), (0.0, 0.25),
                   (0.12, 0.25), (0.0, 0.31)]:
        e = ellipse(px, py, MOTOR_JOINT_N_M)
        ax.plot(px * 1e3 + e[:, 0] * scale, py * 1e3 + e[:, 1] * scale, "w-", lw=1)
        f = float(force_range(np.array(px), np.array(py), MOTOR_JOINT_N_M)[0])
        ax.annotate(f"F_min={f:.0f} N", (px * 1e3, py * 1e3), color="w", ha="center", fontsize=8)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("Force manipulability, motor-driven (Kwon & Song Fig. 2)")
    ax.set_aspect("equal")
    return figure.save(fig, path, dpi=120)

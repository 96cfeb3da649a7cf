"""Contact emulations on the 6-DOF impedance controller (Berkelman, Butler & Hollis 1995, Sec. 4),
each by switching gains, setpoints and frame of hapticbed.rendering.impedance every tick:

- `stiff_wall`: as the compliance centre crosses the surface, its normal axis switches to the
  wall stiffness and extra normal damping ("any problem of chattering during hard contacts can
  be eliminated by increasing the damping normal to the surface") with the setpoint on the
  surface; optionally the UBC braking impulse f = -m v / T for one sample on penetration
  (Salcudean & Vlaar 1994).
- `polyhedral_contact`: a convex polygon of tool vertices against the plane z = surface;
  free / point / line / planar contact from which vertices penetrate (paper's table: point:
  z stiff; line: z and the rotation of the edge into the plane; planar: z, rx, ry).
- `texture`: a rigid surface with sawtooth ridges across x (200 um wide and deep).
- `virtual_box`: the 1 mm square planar box of Fig. 5.

Small rotations: a tool point c (flotor frame) is at p + c + theta x c.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field

from hapticbed.registry import reasoned, renderers
from hapticbed.rendering.impedance import KD_MAX, KP_MAX, Impedance, ImpedanceParams, cross, tool_point

AXIS = {"x": 0, "y": 1, "z": 2}


def point_wrench(c: Sequence[float], f: Sequence[float]) -> list[float]:
    """Wrench at the flotor centre of a force f applied at c."""
    t = cross(c, f)
    return [f[0], f[1], f[2], t[0], t[1], t[2]]


# ----------------------------------------------------------------------------- stiff wall
@renderers.register
class StiffWallParams(ImpedanceParams):
    """`type = "stiff_wall"`: the half-space on the far side of `offset_m` along the normal
    axis; `normal_sign` is the direction of free space (+1: the wall is at coordinates below
    offset). Free-space gains are `stiffness`/`damping`; in contact the normal axis uses
    `wall_stiffness` and `wall_damping` (default: the maximum 23 N/mm and twice the maximum
    damping)."""

    type: Literal["stiff_wall"]
    normal_axis: Literal["x", "y", "z"] = Field("z", description="The axis normal to the wall.")
    normal_sign: Literal[-1, 1] = Field(
        1, description="Direction of free space along the axis (+1: the wall is below offset_m).")
    offset_m: float = Field(-0.001, description="Position of the wall surface along the normal axis, m.")
    wall_stiffness: Annotated[float, Field(ge=0)] = Field(
        KP_MAX[0], description="Stiffness on the normal axis in contact, N/m (default: the paper's 23 N/mm).")
    wall_damping: Annotated[float, Field(ge=0)] = Field(
        2 * KD_MAX[0],
        description="Damping on the normal axis in contact, N s/m (default: twice the maximum).")
    braking_impulse: bool = Field(
        False, description="On contact, one sample of f = -m v / T that stops the flotor (Berkelman Sec. 4).")

    def build(self) -> StiffWall:
        return StiffWall(self)


class StiffWall(Impedance):
    channels = ("in_contact", "braking_impulse_n")

    def reset(self, ctx) -> None:
        super().reset(ctx)
        c = self.cfg
        self.a = AXIS[c.normal_axis]
        self.sign = float(c.normal_sign)
        self.inside = False
        self.pulse = 0.0

    def update(self, t: float, x: Sequence[float], v: Sequence[float]) -> None:
        c, a, r = self.cfg, self.a, self.centre
        pc = x[a] + cross(x[3:6], r)[a]
        inside = self.sign * (c.offset_m - pc) > 0.0
        self.pulse = 0.0
        if inside:
            self.kp[a], self.kd[a], self.sp[a] = c.wall_stiffness, c.wall_damping, c.offset_m
            if not self.inside and c.braking_impulse:
                vc = v[a] + cross(v[3:6], r)[a]
                self.pulse = -self.mass_kg * vc / self.period  # f = -m v / T, one sample
                f = [0.0, 0.0, 0.0]
                f[a] = self.pulse
                self.extra = point_wrench(r, f)
        else:
            self.kp[a], self.kd[a], self.sp[a] = self.kp0[a], self.kd0[a], self.sp0[a]
        self.inside = inside

    @property
    def values(self) -> list[float]:
        return [1.0 if self.inside else 0.0, self.pulse]

    def depth(self, x: np.ndarray) -> np.ndarray:
        return self.sign * (self.cfg.offset_m - tool_point(x, self.cfg.compliance_centre_m)[:, self.a])

    def geometry(self) -> list[dict[str, Any]]:
        n = [0.0] * 6
        n[self.a] = self.sign
        return [{"kind": "plane", "normal": n, "offset_m": self.sign * self.cfg.offset_m,
                 "at_m": list(self.cfg.compliance_centre_m)}]


# ------------------------------------------------------------------------ polyhedral contact
@renderers.register
class PolyhedralParams(ImpedanceParams):
    """`type = "polyhedral_contact"`: `vertices_m` (flotor frame, in order around the polygon)
    against the plane z = surface_z_m (free space above)."""

    type: Literal["polyhedral_contact"]
    vertices_m: list[tuple[float, float, float]] = Field(
        default_factory=lambda: [
        (0.02, 0.02, -0.04), (-0.02, 0.02, -0.04), (-0.02, -0.02, -0.04), (0.02, -0.02, -0.04)],
        description="Vertices of the tool polygon in the flotor frame, in order around it, m.")
    surface_z_m: float = Field(-0.0415, description="Height of the contact plane (free space above), m.")
    contact_stiffness: Annotated[float, Field(ge=0)] = Field(
        KP_MAX[2], description="Normal stiffness per vertex in contact, N/m.")
    contact_damping: Annotated[float, Field(ge=0)] = Field(
        2 * KD_MAX[2], description="Normal damping per vertex in contact, N s/m.")
    rot_stiffness: Annotated[float, Field(ge=0)] = Field(
        KP_MAX[3], description="Rotational stiffness of the contact, N m/rad.")
    rot_damping: Annotated[float, Field(ge=0)] = Field(
        KD_MAX[3], description="Rotational damping of the contact, N m s/rad.")

    def build(self) -> Polyhedral:
        return Polyhedral(self)


FREE, POINT, LINE, PLANAR = 0, 1, 2, 3
STIFF_AXES = {FREE: (), POINT: ("z",), LINE: ("z", "r_edge"), PLANAR: ("z", "rx", "ry")}


def contact_mode(inside: Sequence[int], n: int) -> int:
    """Paper Sec. 4: none -> free; one vertex -> point; two on one edge -> line; three, or
    two not on one edge -> planar."""
    k = len(inside)
    if k == 0:
        return FREE
    if k == 1:
        return POINT
    if k == 2 and (inside[1] - inside[0]) % n in (1, n - 1):
        return LINE
    return PLANAR


class Polyhedral(Impedance):
    channels = ("contact_mode", "contact_force_n")

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.verts = [list(p) for p in self.cfg.vertices_m]
        self.mode = FREE
        self.fz = 0.0

    def update(self, t: float, x: Sequence[float], v: Sequence[float]) -> None:
        c = self.cfg
        th, om = x[3:6], v[3:6]
        zs = [x[2] + p[2] + th[0] * p[1] - th[1] * p[0] for p in self.verts]
        inside = [i for i, z in enumerate(zs) if z < c.surface_z_m]
        n = len(self.verts)
        mode = contact_mode(inside, n)
        self.mode, self.fz = mode, 0.0
        if mode == FREE:
            return
        pts = [self.verts[i] for i in inside]
        cp = [sum([p[k] for p in pts]) / len(pts) for k in range(3)]  # compliance centre
        zc = x[2] + cp[2] + th[0] * cp[1] - th[1] * cp[0]
        vzc = v[2] + om[0] * cp[1] - om[1] * cp[0]
        fz = c.contact_stiffness * (c.surface_z_m - zc) - c.contact_damping * vzc
        self.fz = fz
        w = point_wrench(cp, [0.0, 0.0, fz])
        kr, br = c.rot_stiffness, c.rot_damping
        if mode == LINE:  # constrain the rotation that tips the edge into the plane
            a, b = self.verts[inside[0]], self.verts[inside[1]]
            ex, ey = b[0] - a[0], b[1] - a[1]
            ln = math.hypot(ex, ey) or 1.0
            px, py = -ey / ln, ex / ln  # p = z x e, in the plane, normal to the edge
            tp = -kr * (th[0] * px + th[1] * py) - br * (om[0] * px + om[1] * py)
            w[3] += tp * px
            w[4] += tp * py
        elif mode == PLANAR:
            w[3] += -kr * th[0] - br * om[0]
            w[4] += -kr * th[1] - br * om[1]
        self.extra = w

    @property
    def values(self) -> list[float]:
        return [float(self.mode), self.fz]

    def depth(self, x: np.ndarray) -> np.ndarray:
        v = np.asarray(self.cfg.vertices_m, dtype=float)
        z = x[:, 2:3] + v[None, :, 2] + x[:, 3:4] * v[None, :, 1] - x[:, 4:5] * v[None, :, 0]
        return self.cfg.surface_z_m - z.min(axis=1)

    def geometry(self) -> list[dict[str, Any]]:
        return [{"kind": "plane", "normal": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "offset_m": self.cfg.surface_z_m}]


# ---------------------------------------------------------------------------------- texture
@renderers.register
class TextureParams(ImpedanceParams):
    """`type = "texture"`: rigid surface at surface_z_m with sawtooth ridges across x: height
    h = depth * frac(x / width) (rising ramp, vertical drop), 200 um wide and deep (paper)."""

    type: Literal["texture"]
    surface_z_m: float = Field(-0.0005, description="Height of the surface (ridge bottoms), m.")
    ridge_width_m: Annotated[float, Field(ge=1e-9)] = reasoned(
        200e-6, "Width of one sawtooth ridge along x, m (paper: 200 um).",
        "at least 1 nm, below any texture a hand or a sensor resolves")
    ridge_depth_m: Annotated[float, Field(ge=0)] = Field(
        200e-6, description="Depth of the ridges, m (paper: 200 um).")
    contact_stiffness: Annotated[float, Field(ge=0)] = Field(
        KP_MAX[2], description="Normal stiffness in contact, N/m.")
    contact_damping: Annotated[float, Field(ge=0)] = Field(
        2 * KD_MAX[2], description="Normal damping in contact, N s/m.")

    def build(self) -> Texture:
        return Texture(self)


class Texture(Impedance):
    channels = ("surface_height_m", "contact_force_n")

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.h = 0.0
        self.fz = 0.0

    def height(self, xc: float) -> float:
        c = self.cfg
        u = xc / c.ridge_width_m
        return c.surface_z_m + c.ridge_depth_m * (u - math.floor(u))

    def update(self, t: float, x: Sequence[float], v: Sequence[float]) -> None:
        c, r = self.cfg, self.centre
        d = cross(x[3:6], r)
        self.h = h = self.height(x[0] + d[0])
        zc = x[2] + d[2]
        self.fz = 0.0
        if zc < h:
            vz = v[2] + cross(v[3:6], r)[2]
            self.fz = fz = c.contact_stiffness * (h - zc) - c.contact_damping * vz
            self.extra = point_wrench(r, [0.0, 0.0, fz])

    @property
    def values(self) -> list[float]:
        return [self.h, self.fz]

    def depth(self, x: np.ndarray) -> np.ndarray:
        p = tool_point(x, self.cfg.compliance_centre_m)
        c = self.cfg
        u = p[:, 0] / c.ridge_width_m
        return c.surface_z_m + c.ridge_depth_m * (u - np.floor(u)) - p[:, 2]

    def geometry(self) -> list[dict[str, Any]]:
        return [{"kind": "plane", "normal": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "offset_m": self.cfg.surface_z_m,
                 "at_m": list(self.cfg.compliance_centre_m)}]


# ------------------------------------------------------------------------------ virtual box
@renderers.register
class VirtualBoxParams(ImpedanceParams):
    """`type = "virtual_box"`: a square box in the x-y plane (Fig. 5: 1 mm square) around
    `centre_m`; its walls are stiff springs with normal damping on the tool point."""

    type: Literal["virtual_box"]
    half_width_m: Annotated[float, Field(gt=0)] = Field(
        0.5e-3, description="Half the side of the square box in the x-y plane, m (Fig. 5: 1 mm square).")
    centre_m: tuple[float, float] = Field((0.0, 0.0), description="Centre of the box (x, y), m.")
    wall_stiffness: Annotated[float, Field(ge=0)] = Field(
        KP_MAX[0], description="Stiffness of the box walls, N/m.")
    wall_damping: Annotated[float, Field(ge=0)] = Field(
        KD_MAX[0], description="Normal damping of the box walls, N s/m.")

    def build(self) -> VirtualBox:
        return VirtualBox(self)


class VirtualBox(Impedance):
    channels = ("wall_force_n",)

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.fmag = 0.0

    def update(self, t: float, x: Sequence[float], v: Sequence[float]) -> None:
        c, r = self.cfg, self.centre
        d, dv = cross(x[3:6], r), cross(v[3:6], r)
        f = [0.0, 0.0, 0.0]
        hw, k, b = c.half_width_m, c.wall_stiffness, c.wall_damping
        for a in (0, 1):
            p = x[a] + d[a] - c.centre_m[a]
            if p > hw:
                f[a] = k * (hw - p) - b * (v[a] + dv[a])
            elif p < -hw:
                f[a] = k * (-hw - p) - b * (v[a] + dv[a])
        self.fmag = math.hypot(f[0], f[1])
        if self.fmag > 0.0:
            self.extra = point_wrench(r, f)

    @property
    def values(self) -> list[float]:
        return [self.fmag]

    def depth(self, x: np.ndarray) -> np.ndarray:
        p = tool_point(x, self.cfg.compliance_centre_m)[:, :2] - np.asarray(self.cfg.centre_m)
        return np.abs(p).max(axis=1) - self.cfg.half_width_m

    def geometry(self) -> list[dict[str, Any]]:
        c = self.cfg
        return [{"kind": "box", "centre_m": [c.centre_m[0], c.centre_m[1], 0.0], "at_m": list(c.compliance_centre_m),
                 "half_size_m": [c.half_width_m, c.half_width_m, 0.0]}]

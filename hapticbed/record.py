"""Rerun recording of a run: time series, the device in 3D, the wall, the handle force.

Everything is sent in column batches after the run (`rr.send_columns`): a per-tick `rr.log`
costs ~200-300 us per tick here, ten times the physics (measured-facts.md). The recording
carries the full scenario (as JSON) and the versions, so a log alone is enough to re-run it.

Entity layout (timeline `sim`, a duration in seconds):
    /position/{true,measured}/<axis>     m
    /velocity/{true,estimated}/<axis>    m/s
    /force/{commanded,applied,hand}/<axis>  N  (applied: by the motors at the handle, truth)
    /torque/{commanded,applied}/<joint>  N m at the joint
    /energy/device                       J, cumulative motor work
    /contact/depth                       m (> 0 inside the environment)
    /channels/<name>                     renderer-specific signals (e.g. PO/PC energy)
    /world/...                           bodies (transforms per frame), wall, force arrow
                                         (6-DOF: also the torque arrow /world/handle_torque)
    /meta/scenario, /meta/versions, /meta/metrics   text documents
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

AXES = ("x", "y", "z", "rx", "ry", "rz")
FORCE_SCALE_M_PER_N = 0.002  # arrow length per newton in the 3D view
TORQUE_SCALE_M_PER_N_M = 0.05  # arrow length per newton metre (6-DOF devices)


def versions() -> dict[str, str]:
    from hapticbed import __version__

    return {"hapticbed": __version__, "mujoco": mujoco.__version__, "rerun": rr.__version__,
            "numpy": np.__version__}


def blueprint(series_roots: Sequence[str]) -> rrb.Blueprint:
    """3D view of the device on the left, the time series stacked on the right."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="device"),
            rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/{r}", name=r) for r in series_roots]),
            column_shares=[2, 3],
        ),
        collapse_panels=True,
    )


def _series(rec: rr.RecordingStream, path: str, times: rr.TimeColumn, values: np.ndarray) -> None:
    rr.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=values), recording=rec)


def _axis_series(rec, root: str, times, arr: np.ndarray | None, names: Sequence[str]) -> None:
    if arr is None:
        return
    for i in range(arr.shape[1]):
        _series(rec, f"{root}/{names[i]}", times, arr[:, i])


def _geoms(m: mujoco.MjModel, body: int) -> list:
    """Simple shapes for a body's geoms, in the body frame: capsules (MuJoCo's are centred
    on geom_pos along local z; Rerun's start at the translation along +z), spheres, boxes."""
    shapes = []
    for g in np.flatnonzero(m.geom_bodyid == body):
        typ, size, pos = m.geom_type[g], m.geom_size[g], m.geom_pos[g]
        w, x, y, z = m.geom_quat[g]
        quat = rr.Quaternion(xyzw=[x, y, z, w])
        color = (np.clip(m.geom_rgba[g], 0, 1) * 255).astype(np.uint8)
        if typ == mujoco.mjtGeom.mjGEOM_CAPSULE:
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, m.geom_quat[g])
            start = pos - size[1] * mat.reshape(3, 3)[:, 2]
            shapes.append(rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[start],
                                        quaternions=[quat], colors=[color]))
        elif typ == mujoco.mjtGeom.mjGEOM_SPHERE:
            shapes.append(rr.Ellipsoids3D(centers=[pos], half_sizes=[[size[0]] * 3], colors=[color],
                                          fill_mode="solid"))
        elif typ == mujoco.mjtGeom.mjGEOM_CYLINDER:  # centred on geom_pos along local z
            shapes.append(rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[pos],
                                         quaternions=[quat], colors=[color]))
        elif typ == mujoco.mjtGeom.mjGEOM_BOX:
            shapes.append(rr.Boxes3D(centers=[pos], half_sizes=[size], quaternions=[quat],
                                     colors=[color], fill_mode="solid"))
    return shapes


def _bodies(rec, res, times_hz: float) -> None:
    """Replay the recorded qpos through mj_kinematics at `times_hz` and log a transform per body."""
    m = res.device.model
    d = mujoco.MjData(m)
    period = res.scenario.servo_period_s
    stride = max(1, int(round(1.0 / (times_hz * period))))
    idx = np.arange(0, len(res.t), stride)
    if idx.size == 0:
        return
    pos = np.zeros((idx.size, m.nbody, 3))
    quat = np.zeros((idx.size, m.nbody, 4))
    for j, i in enumerate(idx):
        d.qpos[:] = res.qpos[i]
        mujoco.mj_kinematics(m, d)
        pos[j] = d.xpos
        quat[j] = d.xquat[:, [1, 2, 3, 0]]  # MuJoCo wxyz -> Rerun xyzw
    times = rr.TimeColumn("sim", duration=res.t[idx])
    for b in range(1, m.nbody):
        name = m.body(b).name or f"body{b}"
        path = f"/world/bodies/{name}"
        rr.send_columns(path, indexes=[times],
                        columns=rr.Transform3D.columns(translation=pos[:, b], quaternion=quat[:, b]),
                        recording=rec)
        for i, shape in enumerate(_geoms(m, b)):
            rec.log(f"{path}/geom{i}", shape, static=True)
    # handle force arrow (applied by the device, truth), in world coordinates
    site = res.device.handle_site
    hp = np.zeros((idx.size, 3))
    for j, i in enumerate(idx):
        d.qpos[:] = res.qpos[i]
        mujoco.mj_kinematics(m, d)
        hp[j] = d.site_xpos[site]
    f = res.f_applied[idx]
    axes = np.asarray(res.device.task_axes)
    vec = (f @ axes) * FORCE_SCALE_M_PER_N
    rr.send_columns("/world/handle_force", indexes=[times],
                    columns=rr.Arrows3D.columns(origins=hp, vectors=vec), recording=rec)
    for i, shape in enumerate(_geoms(m, 0)):  # fixed parts (e.g. the maglev stator)
        rec.log(f"/world/fixed/geom{i}", shape, static=True)
    if res.device.n_task == 6:  # 6-DOF: the torque half of the wrench, drawn at the grip
        tq = res.f_applied[idx][:, 3:6] * TORQUE_SCALE_M_PER_N_M
        rr.send_columns("/world/handle_torque", indexes=[times],
                        columns=rr.Arrows3D.columns(origins=hp, vectors=tq), recording=rec)


def _environment(rec, res) -> None:
    axes = np.asarray(res.device.task_axes)
    for i, g in enumerate(res.renderer.geometry()):
        if g.get("kind") != "plane":
            continue
        n = np.asarray(g["normal"]) @ axes
        n3 = n / np.linalg.norm(n)
        centre = n3 * g["offset_m"]
        # a thin slab 0.4 m wide on the wall side of the surface
        half = np.where(np.abs(n3) > 0.5, 0.002, 0.2)
        half[2] = 0.03 if abs(n3[2]) < 0.5 else half[2]
        rec.log(f"/world/environment/wall{i}",
                rr.Boxes3D(centers=[centre - n3 * 0.002], half_sizes=[half],
                           colors=[[200, 80, 60, 90]], fill_mode="solid"), static=True)


def write(res, path: str | Path) -> Path:
    """Write `res` as a Rerun .rrd file at `path` (atomically: a temp file, then rename)."""
    path = Path(path)
    tmp = path.with_suffix(".rrd.part")
    s = res.scenario
    dev = res.device
    rec = rr.RecordingStream("hapticbed", recording_id=f"{s.name}-seed{s.seed}", send_properties=False)
    rec.save(str(tmp))
    rec.send_recording_name(s.name)
    rec.log("/meta/scenario", rr.TextDocument(json.dumps(s.to_dict(), indent=2), media_type="text/plain"), static=True)
    rec.log("/meta/versions", rr.TextDocument(json.dumps(versions()), media_type="text/plain"), static=True)
    rec.log("/meta/metrics", rr.TextDocument(json.dumps(res.metrics, default=float), media_type="text/plain"), static=True)
    times = rr.TimeColumn("sim", duration=res.t)
    ax = AXES[: dev.n_task]
    joints = list(dev.sensed_joints)
    _axis_series(rec, "/position/true", times, res.x_true, ax)
    _axis_series(rec, "/position/measured", times, res.x_meas, ax)
    _axis_series(rec, "/velocity/true", times, res.v_true, ax)
    _axis_series(rec, "/velocity/estimated", times, res.v_est, ax)
    _axis_series(rec, "/force/commanded", times, res.f_cmd, ax)
    _axis_series(rec, "/force/applied", times, res.f_applied, ax)
    _axis_series(rec, "/force/hand", times, res.hand_force, ax)
    _axis_series(rec, "/torque/commanded", times, res.tau_cmd, joints)
    _axis_series(rec, "/torque/applied", times, res.joint_torque, joints)
    _series(rec, "/energy/device", times, res.device_energy_j)
    roots = ["position", "velocity", "force", "torque", "energy"]
    depth = res.depth
    if depth is not None:
        _series(rec, "/contact/depth", times, depth)
        roots.append("contact")
    for name, values in res.channels.items():
        _series(rec, f"/channels/{name}", times, values)
    if res.channels:
        roots.append("channels")
    _environment(rec, res)
    _bodies(rec, res, s.record.bodies_hz)
    rec.send_blueprint(blueprint(roots))
    rec.flush()
    rec.disconnect()
    tmp.replace(path)
    return path

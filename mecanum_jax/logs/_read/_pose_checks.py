"""Sense checks of ground truth as read: quaternion length and order, up axis, lost tracking.

A capture system writes what it was set up to write, and a log in the wild is rarely set up
the way a reader assumes. Before the poses become ``Log.pose``:

1. the read options are applied: ``quat_order`` (the components written in the message's x, y,
   z, w fields), ``pose_unit`` (metres, centimetres or millimetres) and ``pose_up`` (the capture
   frame's up axis; the poses are turned into a right-handed z-up frame);
2. quaternions are normalised, with a warning when they are far from unit length (the yaw of a
   scaled quaternion is wrong);
3. lost tracking is dropped: samples exactly at the origin, or with exactly the identity
   orientation, away from where their neighbours are (what many capture systems send when
   they lose the body);
4. the motion is checked against the frame: a ground robot moves in a plane, so the normal of
   the plane its positions span and the axis its orientation turns about must both be the up
   axis. Where they are not, one line names what was found and the flag that fixes it
   (``--gt-up``, ``--quat-order``); those findings make the ground truth unusable for a
   calibration (``Poses.findings``).
"""

from __future__ import annotations

import numpy as np

UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001}
AXES = "xyz"
NORM_WARN = 0.02  # |quaternion| further than 2% from 1: warned (then normalised)
PLANAR = 5.0  # positions spread 5x more along their 2nd axis than the 3rd: they span a plane
ALIGNED = 0.9  # a direction within ~25 deg of a coordinate axis is that axis
TURN_MIN = np.radians(20.0)  # relative rotations smaller than this give no reliable axis
LOST_AWAY = 0.05  # m: a sample at the origin whose neighbours are this far away: lost tracking
LOST_TURN = np.radians(5.0)  # identity orientation, neighbours this far from it: lost tracking


def _up_map(up: str) -> np.ndarray:
    """Rows: the z-up frame's x, y, z axes in the capture frame (right-handed)."""
    return {"z": np.eye(3), "y": np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]),
            "x": np.array([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])}[up]


def _reorder(q: np.ndarray, order: str) -> np.ndarray:
    """(n, 4) x, y, z, w from the message's fields written in ``order``."""
    return q if order == "xyzw" else q[:, [1, 2, 3, 0]]


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (n, 4) x, y, z, w quaternions."""
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], 1)


def plane_normal(p: np.ndarray) -> np.ndarray | None:
    """Unit normal of the plane the positions (n, 3) span, or None (a line, a point, 3-D)."""
    if len(p) < 10:
        return None
    ev, V = np.linalg.eigh(np.cov((p - p.mean(0)).T))
    sd = np.sqrt(np.maximum(ev, 0))
    if not (sd[1] > PLANAR * sd[0] and sd[1] > 0):
        return None
    return V[:, 0]


def rotation_axis(q: np.ndarray) -> np.ndarray | None:
    """Unit axis (in the capture frame) the orientations (n, 4: x, y, z, w) turn about, or None
    when they turn less than ``TURN_MIN`` from the first."""
    if len(q) < 10:
        return None
    step = max(1, len(q) // 2000)
    qs = q[::step]
    conj0 = np.broadcast_to(q[0] * [-1, -1, -1, 1], qs.shape)
    r = _mul(qs, conj0)  # world-frame rotation from the first orientation
    r = r * np.where(r[:, 3:] < 0, -1.0, 1.0)
    ang = 2 * np.arccos(np.clip(r[:, 3], -1, 1))
    use = (ang > TURN_MIN) & (ang < np.pi - TURN_MIN)
    if use.sum() < 5:
        return None
    ax = r[use, :3] / np.linalg.norm(r[use, :3], axis=1, keepdims=True)
    ax = ax * np.where(ax @ ax[0] < 0, -1.0, 1.0)[:, None]
    m = ax.mean(0)
    return m / np.linalg.norm(m)


def _axis_name(v: np.ndarray | None) -> str | None:
    if v is None:
        return None
    i = int(np.argmax(np.abs(v)))
    return AXES[i] if abs(v[i]) > ALIGNED else "?"


def _lost(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Samples that look like lost tracking (see the module docstring)."""
    origin = np.all(p == 0.0, axis=1)
    ident = np.all(q[:, :3] == 0.0, axis=1) & (np.abs(q[:, 3]) == 1.0)
    bad = np.zeros(len(p), bool)
    if origin.any() and not origin.all():
        good = np.flatnonzero(~origin)
        for i in np.flatnonzero(origin):
            j = np.searchsorted(good, i)
            near = [good[k] for k in (j - 1, j) if 0 <= k < len(good)]
            bad[i] = min(float(np.linalg.norm(p[n])) for n in near) > LOST_AWAY
    if ident.any() and ident.mean() < 0.5:
        good = np.flatnonzero(~ident)
        for i in np.flatnonzero(ident):
            j = np.searchsorted(good, i)
            near = [good[k] for k in (j - 1, j) if 0 <= k < len(good)]
            turn = [2 * np.arccos(min(1.0, abs(float(q[n, 3])))) for n in near]
            bad[i] |= min(turn) > LOST_TURN
    return bad


def sense(a: np.ndarray, o, what: str,
          warnings: list[str]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Apply the options to raw poses and check them (see the module docstring).

    Args:
        a: (n, 7) x, y, z and the quaternion fields x, y, z, w as written in the messages.
        o: the [`ReadOptions`][mecanum_jax.logs.ReadOptions] (``quat_order``, ``pose_unit``, ``pose_up``).
        what: how messages name the ground truth (``ground truth on '/topic'``).
        warnings: the read's warnings (appended to).

    Returns:
        ``(poses, keep, findings)``: the (m, 7) poses kept, in metres in a z-up frame with unit
        quaternions x, y, z, w; the (n,) mask of the rows kept (lost tracking dropped); the
        findings (one line each) that make them unusable as ground truth.
    """
    p = a[:, :3] * UNIT[o.pose_unit]
    q = _reorder(a[:, 3:], o.quat_order)
    n = np.linalg.norm(q, axis=1)
    q = q / n[:, None]
    far = np.abs(n - 1.0) > NORM_WARN
    if far.any():
        warnings.append(f"{what}: {int(far.sum())} of {len(n)} quaternions are not of unit length "
                        f"(median length {np.median(n):.3g}): normalised")
    lost = _lost(p, q)
    if lost.any():
        warnings.append(f"{what}: {int(lost.sum())} sample(s) at exactly the origin or the "
                        "identity orientation, away from their neighbours (lost tracking): dropped")
    p, q = p[~lost], q[~lost]
    findings = []
    normal, axis = plane_normal(p), rotation_axis(q)
    n_ax, r_ax = _axis_name(normal), _axis_name(axis)
    if "?" in (n_ax, r_ax):
        findings.append(f"{what}: the robot does not move in a plane of the capture frame's axes "
                        "(a tilted capture frame?): ground truth of a ground robot needs its up "
                        "axis along x, y or z (--gt-up)")
    elif r_ax is not None and n_ax not in (None, r_ax):
        other = "wxyz" if o.quat_order == "xyzw" else "xyzw"
        alt = _axis_name(rotation_axis(_reorder(a[~lost, 3:], other)))
        fix = (f"the quaternion components look written in the order {other} (read with "
               f"--quat-order {other})" if alt == n_ax else "check --quat-order and the tracked body")
        findings.append(f"{what}: the orientation turns about the capture frame's {r_ax} axis "
                        f"while the robot moves in the plane normal to {n_ax}: {fix}")
    else:
        up = n_ax or r_ax
        if up not in (None, o.pose_up):
            seen = "moves in the plane normal to" if n_ax else "turns about"
            findings.append(f"{what}: the robot {seen} the capture frame's {up} axis, not its "
                            f"{o.pose_up} axis: that frame's up axis is {up} (read with --gt-up "
                            f"{up})")
    R = _up_map(o.pose_up)
    out = np.concatenate([p @ R.T, np.concatenate([q[:, :3] @ R.T, q[:, 3:]], 1)], 1)
    return out, ~lost, findings

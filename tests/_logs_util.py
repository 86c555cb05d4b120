"""Helpers for the log tests: small simulated trajectories and hand-made (bad) MCAP files."""

from __future__ import annotations

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from mecanum_jax.logs._container import _cdr as cdr
from mecanum_jax.logs._container._msgdefs import JOINT_STATE, msgdef
from mecanum_jax.logs._write._writer import DEFAULT_JOINTS

START = 1_700_000_000 * 10**9


def wheel_signals(n: int, dt: float = 0.005, seed: int = 0):
    """Smooth (n, 4) wheel angles, rates and torques (not a simulation)."""
    rng = np.random.default_rng(seed)
    t = dt * np.arange(n)
    f = rng.uniform(0.2, 1.0, 4)
    ph = rng.uniform(0, 2 * np.pi, 4)
    dphi = 2.0 + np.sin(2 * np.pi * f * t[:, None] + ph)
    phi = 2.0 * t[:, None] - np.cos(2 * np.pi * f * t[:, None] + ph) / (2 * np.pi * f)
    tau = 0.05 * np.cos(2 * np.pi * f * t[:, None] + ph)
    return t, phi, dphi, tau


def write_joint_log(path, *, n=400, dt=0.005, names=DEFAULT_JOINTS, phi=None, dphi=None,
                    tau=None, stamp_ns=None, log_ns=None, sec=None, nsec=None,
                    topic="/joint_states", message_encoding="cdr", schema_name=JOINT_STATE,
                    schema_text=None, schema_encoding="ros2msg", metadata=None,
                    chunked=True, indexed=True, compression="zstd", effort=True,
                    extra=None, profile="ros2"):
    """Write a JointState-only log with full control over every field.

    ``phi``/``dphi``/``tau`` default to :func:`wheel_signals`; ``tau=False`` (or
    ``effort=False``) writes an empty effort sequence; ``sec``/``nsec`` override the stamps
    byte for byte (to write nonsense such as nanosec >= 1e9).
    Returns the (t, phi, dphi, tau) written.
    """
    t, p0, v0, e0 = wheel_signals(n, dt)
    phi = p0 if phi is None else np.asarray(phi, float)
    dphi = v0 if dphi is None else np.asarray(dphi, float)
    tau = e0 if tau is None else tau
    if tau is False:
        effort = False
    stamp_ns = START + np.round(t * 1e9).astype(np.int64) if stamp_ns is None else stamp_ns
    log_ns = stamp_ns if log_ns is None else log_ns
    tmpl = cdr.joint_state(names, effort=effort)
    vals = dict(stamp=stamp_ns, position=phi, velocity=dphi)
    if effort:
        vals["effort"] = tau
    rows = tmpl.fill(n, **vals)
    if sec is not None:
        st = np.empty(n, dtype=[("s", "<i4"), ("n", "<u4")])
        st["s"], st["n"] = sec, nsec
        rows[:, 4:12] = st.view(np.uint8).reshape(n, 8)
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}[compression]
    with open(path, "wb") as fh:
        w = Writer(fh, compression=comp, use_chunking=chunked,
                   index_types=IndexType.ALL if indexed else IndexType.NONE,
                   use_summary_offsets=indexed, use_statistics=indexed,
                   repeat_channels=indexed, repeat_schemas=indexed, enable_data_crcs=True)
        w.start(profile=profile, library="test")
        text = msgdef(JOINT_STATE) if schema_text is None else schema_text
        sid = w.register_schema(name=schema_name, encoding=schema_encoding, data=text.encode())
        cid = w.register_channel(topic=topic, message_encoding=message_encoding, schema_id=sid)
        for j in range(n):
            w.add_message(channel_id=cid, log_time=int(log_ns[j]), publish_time=int(log_ns[j]),
                          sequence=j, data=rows[j].tobytes())
        for name, rec in (metadata or {}).items():
            w.add_metadata(name, rec)
        if extra is not None:
            extra(w)
        w.finish()
    return t, phi, dphi, tau


_STAMPED = {
    "geometry_msgs/msg/PoseStamped": (
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
        ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
         "geometry_msgs/Point", "geometry_msgs/Quaternion"]),
    "geometry_msgs/msg/PoseWithCovarianceStamped": (
        "std_msgs/Header header\ngeometry_msgs/PoseWithCovariance pose\n",
        ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseWithCovariance",
         "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"]),
    "sensor_msgs/msg/Imu": (
        "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
        "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
        "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
        "float64[9] linear_acceleration_covariance\n",
        ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Quaternion",
         "geometry_msgs/Vector3"]),
}


def stamped_msgdef(msgtype: str) -> str:
    """ros2msg text of PoseStamped, PoseWithCovarianceStamped or Imu (for test logs)."""
    from mecanum_jax.logs._container._msgdefs import _DEFS, _SEP

    own, deps = _STAMPED[msgtype]
    return own + "".join(f"{_SEP}\nMSG: {d}\n{_DEFS[d]}" for d in deps)


def pose_message(msgtype, stamp_ns, x, y, yaw, frame="world", yaw_rate=0.0) -> dict:
    """A PoseStamped / PoseWithCovarianceStamped / Imu message as a dict for serialize_dynamic."""
    sec, nsec = divmod(int(stamp_ns), 10**9)
    header = {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": frame}
    q = {"x": 0.0, "y": 0.0, "z": float(np.sin(yaw / 2)), "w": float(np.cos(yaw / 2))}
    pose = {"position": {"x": float(x), "y": float(y), "z": 0.1}, "orientation": q}
    if msgtype.endswith("Imu"):
        v = {"x": 0.0, "y": 0.0, "z": float(yaw_rate)}
        return {"header": header, "orientation": q, "orientation_covariance": [0.0] * 9,
                "angular_velocity": v, "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.81},
                "linear_acceleration_covariance": [0.0] * 9}
    if msgtype.endswith("CovarianceStamped"):
        return {"header": header, "pose": {"pose": pose, "covariance": [0.0] * 36}}
    return {"header": header, "pose": pose}


def add_topic(w, topic, msgtype, messages, log_ns) -> None:
    """Register ``topic`` on an mcap Writer and add ``messages`` (dicts) at ``log_ns``."""
    from mcap_ros2._dynamic import serialize_dynamic

    text = stamped_msgdef(msgtype)
    enc = serialize_dynamic(msgtype, text)[msgtype]
    sid = w.register_schema(name=msgtype, encoding="ros2msg", data=text.encode())
    cid = w.register_channel(topic=topic, message_encoding="cdr", schema_id=sid)
    for j, (m, lt) in enumerate(zip(messages, log_ns, strict=True)):
        w.add_message(channel_id=cid, log_time=int(lt), publish_time=int(lt), sequence=j,
                      data=bytes(enc(m)))

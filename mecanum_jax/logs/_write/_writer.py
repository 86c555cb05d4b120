"""Write simulated trajectories as MCAP logs, the way a ROS 2 robot (or a Foxglove user) logs.

Encodings:

* ``"cdr"`` (default): profile ``ros2``, ``ros2msg`` schemas, CDR messages, as
  ``ros2 bag record -s mcap`` writes them: ``/joint_states`` (sensor_msgs/msg/JointState:
  position [rad], velocity [rad/s], effort [N m], the applied torque), ``/odom``
  (nav_msgs/msg/Odometry, ``odom`` -> ``base_link``, twist in the body frame) and ``/tf``
  (tf2_msgs/msg/TFMessage: ``odom`` -> ``base_link`` and each wheel), which Foxglove's 3D
  panel draws as the robot moving.
* ``"json"``: no profile, ``jsonschema`` channels with Foxglove's schemas:
  ``/joint_states`` foxglove.JointStates, ``/odom`` foxglove.Odometry, ``/tf``
  foxglove.FrameTransform; for users outside ROS.

Metadata records: ``robot`` (geometry R, r, sx, sy [m], total mass m_pc [kg], g, the joint
names in wheel order, what the effort field holds) and, for simulated logs, ``simulation``
(the true A, B, C, f, the model, and ``hold``: how the logged effort acted between samples).

Files are zstd-chunked with CRCs (chunk, data section and summary) and written through
``mecanum_jax.internal.atomic_write`` (a temporary beside the target, renamed when complete);
the output path is checked (``check_output``) before anything is encoded.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
from collections.abc import Sequence
from importlib import resources
from typing import Any

import numpy as np

from mecanum_jax import OptionError
from mecanum_jax.internal import (
    atomic_write,
    check_choice,
    check_finite,
    check_int,
    check_output,
    check_positive,
)

from .._container import _cdr as cdr
from .._container._msgdefs import JOINT_STATE, ODOMETRY, TF_MESSAGE, msgdef
from ._sensor import Sensor

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    from mecanum_jax import ModelParams, Trajectory

DEFAULT_JOINTS = ("front_left_wheel_joint", "front_right_wheel_joint",
                  "rear_left_wheel_joint", "rear_right_wheel_joint")
"""The wheel joint names [`write_log`][mecanum_jax.logs.write_log] uses, in wheel order 1 FL, 2 FR, 3 RL, 4 RR."""
DEFAULT_START_NS = 1_700_000_000 * 1_000_000_000  # 2023-11-14T22:13:20Z: reproducible stamps
# the integers that reach the MCAP writer: log and publish times are unsigned 64-bit ns, a ROS
# stamp's seconds are 32-bit (builtin_interfaces/Time.sec, int32: until 2038-01-19T03:14:07Z),
# a message's sequence number is unsigned 32-bit
MAX_STAMP_NS = (2**31 - 1) * 1_000_000_000 + 999_999_999
MAX_SEQUENCE = 2**32 - 1
_TIMES = "MCAP's unsigned 64-bit nanoseconds and a ROS stamp's 32-bit seconds (until 2038-01-19)"
ENCODINGS = ("cdr", "json")
COMPRESSIONS = ("zstd", "lz4", "none")
_WHEEL_XY = ((1, 1), (1, -1), (-1, 1), (-1, -1))  # wheels 1 FL, 2 FR, 3 RL, 4 RR: signs of (sx, sy)


def _num(v) -> str:
    a = np.asarray(v, float)
    return repr(float(a)) if a.ndim == 0 else ",".join(repr(float(x)) for x in a.ravel())


def _robot_metadata(p, joint_names, effort: str) -> dict[str, str]:
    from mecanum_jax import platform_mass

    return {
        "R": _num(p.R), "r": _num(p.r), "sx": _num(p.sx), "sy": _num(p.sy),
        "mass": _num(platform_mass(p)), "g": _num(p.g),
        "joints": ",".join(joint_names), "wheel_order": "1 FL, 2 FR, 3 RL, 4 RR",
        "effort": effort, "units": "m, kg, rad, rad/s, N m",
    }


def _simulation_metadata(p, model, hold, kt, sensor: Sensor, extra) -> dict[str, str]:
    out = {"A": _num(p.A), "B": _num(p.B), "C": _num(p.C), "f": _num(p.f), "g": _num(p.g),
           "model": str(model), "hold": str(hold), "generator": "mecanum-jax"}
    if getattr(p, "b", None) is not None:
        out["b"] = _num(p.b)
    if kt is not None:
        out["kt"] = _num(kt)
    out.update(sensor.to_metadata())
    out.update({k: str(v) for k, v in (extra or {}).items()})
    return out


def _wheel_frame(name: str) -> str:
    return name[: -len("_joint")] if name.endswith("_joint") else f"{name}_link"


def _as_numpy(traj) -> dict[str, np.ndarray]:
    return {f.name: np.asarray(getattr(traj, f.name)) for f in dataclasses.fields(traj)}


def _slice(tree, i):
    """Robot ``i`` of a batched dataclass pytree (unbatched leaves, e.g. a shared scalar g or
    a None viscous friction, are kept as they are)."""
    def one(v):
        return v if v is None or np.ndim(v) == 0 else np.asarray(v)[i]

    return type(tree)(**{f.name: one(getattr(tree, f.name)) for f in dataclasses.fields(tree)})


def batch_paths(path: pathlib.Path, n: int) -> list[pathlib.Path]:
    """The file names of a batch of n logs: ``run_{i}.mcap`` formatted, or ``run_0.mcap``, ... .

    Args:
        path: the name given: with a ``{i}`` field (``run_{i:03d}.mcap``) it is formatted with
            each robot's index, else ``stem_<i>.mcap`` beside it.
        n: number of robots in the batch.

    Returns:
        The n paths, robot 0 first.
    """
    if "{i" in path.name:
        return [path.with_name(path.name.format(i=i)) for i in range(n)]
    width = len(str(n - 1))
    return [path.with_name(f"{path.stem}_{i:0{width}d}{path.suffix}") for i in range(n)]


@dataclasses.dataclass(frozen=True)
class WriteOptions:
    """How [`write_log`][mecanum_jax.logs.write_log] writes a log (every field has a default).

    Attributes:
        model: 'paper' or 'rolling', recorded in the ``simulation`` metadata.
        hold: how ``traj.tau`` acted between samples ('zoh', 'linear'), recorded likewise.
        encoding: 'cdr' (ROS 2) or 'json' (Foxglove schemas).
        joint_names: the four wheel joint names, wheel order 1 FL, 2 FR, 3 RL, 4 RR.
        sensor: [`Sensor`][mecanum_jax.logs.Sensor] realism (quantisation, noise, jitter, latency, drops);
            None publishes the exact samples.
        seed: seeds the sensor effects (robot ``i`` of a batch uses ``seed + i``).
        kt: if given, the effort field holds motor current ``tau / kt`` [A] instead of
            torque, and ``robot.effort`` says 'current'.
        truth: write the ``simulation`` record with the true parameters.
        start_ns: epoch time of the first sample [ns], 0 .. ``MAX_STAMP_NS`` (a ROS stamp's
            32-bit seconds; MCAP's times are unsigned 64-bit ns).
        wheel_tf: also publish ``base_link`` -> wheel transforms on /tf (cdr only).
        compression: 'zstd', 'lz4' or 'none'.
        chunk_size: target uncompressed chunk size [bytes].
        metadata: extra metadata records ``{name: {key: value}}``.
        simulation_info: extra keys for the ``simulation`` record (excitation, dt, ...).
    """

    model: str | None = "paper"
    hold: str | None = "zoh"
    encoding: str = "cdr"
    joint_names: Sequence[str] = DEFAULT_JOINTS
    sensor: Sensor | None = None
    seed: int = 0
    kt: float | None = None
    truth: bool = True
    start_ns: int = DEFAULT_START_NS
    wheel_tf: bool = True
    compression: str = "zstd"
    chunk_size: int = 1 << 20
    metadata: dict[str, dict[str, str]] | None = None
    simulation_info: dict[str, Any] | None = None


def _check(o: WriteOptions) -> None:
    check_choice("encoding", o.encoding, ENCODINGS)
    check_choice("compression", o.compression, COMPRESSIONS)
    if isinstance(o.joint_names, str) or len(o.joint_names) != 4 or len(set(o.joint_names)) != 4:
        raise OptionError("joint_names", o.joint_names, "must be four distinct names")
    check_int("seed", o.seed, minimum=0)
    check_int("chunk_size", o.chunk_size, minimum=1, maximum=2**63 - 1)
    start = check_int("start_ns", o.start_ns)
    if not 0 <= start <= MAX_STAMP_NS:
        raise OptionError("start_ns", o.start_ns, f"must lie in [0, {MAX_STAMP_NS}] ns: {_TIMES}")
    if o.kt is not None:
        check_positive("kt", o.kt)


def write_log(
    path: str | os.PathLike,
    traj: Trajectory,
    params: ModelParams,
    options: WriteOptions | None = None,
    **kwargs,
) -> pathlib.Path | list[pathlib.Path]:
    """Write a simulated trajectory as an MCAP log, one message per trajectory instant.

    Args:
        path: output file (its folder must exist; an existing file is replaced atomically).
            For a batch (``traj.t`` of shape (B, T)) each robot goes to its own file:
            ``path`` may contain ``{i}`` (e.g. ``run_{i:03d}.mcap``), else ``stem_<i>.mcap``.
        traj: a [`Trajectory`][mecanum_jax.Trajectory] (time leading), sampled at the log rate.
        params: the [`ModelParams`][mecanum_jax.ModelParams] that produced it (geometry and truth);
            batched along with ``traj`` or shared.
        options: a [`WriteOptions`][mecanum_jax.logs.WriteOptions] (default: all defaults).
        **kwargs: fields of [`WriteOptions`][mecanum_jax.logs.WriteOptions]; they override ``options``.

    Returns:
        The path written (a list of paths for a batch).

    Raises:
        OptionError: a bad option; bad shapes; times that do not fit the file (``start_ns``
            plus the trajectory's times must lie in 0 .. ``MAX_STAMP_NS`` ns: MCAP's unsigned
            64-bit nanoseconds and a ROS stamp's 32-bit seconds), or more than 2**32 samples
            (a message's sequence number is unsigned 32-bit). The message names the value
            and the range.
        OutputError: the output cannot be written (its folder is missing, ...).

    Examples:
        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> from mecanum_jax.logs import read_log, write_log
        >>> p = mj.ModelParams.paper()
        >>> s0 = mj.State.from_body(p, jnp.array([0.3, 0.0, 0.0]))
        >>> traj = mj.simulate(p, s0, jnp.full(4, 0.02), 1e-3, 2000, save_every=5)  # 2 s at 200 Hz
        >>> path = write_log("run.mcap", traj, p)
        >>> read_log(path).phi.shape
        (401, 4)
    """
    names = {f.name for f in dataclasses.fields(WriteOptions)}
    unknown = sorted(set(kwargs) - names)
    if unknown:
        raise OptionError(unknown[0], kwargs[unknown[0]], "is not a write option; the options "
                                                          "are " + ", ".join(sorted(names)))
    o = dataclasses.replace(options or WriteOptions(), **kwargs)
    _check(o)
    path = pathlib.Path(path)
    t = np.asarray(traj.t)
    if t.ndim == 2:
        paths = batch_paths(path, t.shape[0])
        for pi in paths:
            check_output(pi)
        p_batched = np.ndim(params.A) > 0
        for i, pi in enumerate(paths):
            write_log(pi, _slice(traj, i), _slice(params, i) if p_batched else params,
                      dataclasses.replace(o, seed=o.seed + i))
        return paths
    if t.ndim != 1 or len(t) < 2:
        raise OptionError("traj.t", f"<array of shape {t.shape}>", "must have shape (T,) with T >= 2")
    check_finite("traj.t", t)
    check_sequence(len(t))
    check_output(path)
    sensor = o.sensor or Sensor()
    tr = _as_numpy(traj)
    s = sensor.apply(tr["t"] - tr["t"][0], tr["phi"], tr["dphi"], tr["tau"], o.seed)
    keep = s["keep"]
    effort = s["tau"] / o.kt if o.kt is not None else s["tau"]
    stamp_ns = stamps_ns(o.start_ns, s["stamp"])
    log_ns = stamps_ns(o.start_ns, s["log"])
    beta = tr["beta"]
    pose = np.concatenate([np.stack([tr["x_S"], tr["y_S"], np.zeros_like(beta)], -1),
                           cdr.yaw_quaternion(beta)], -1)
    vb = tr["v_body"]
    twist = np.stack([vb[:, 0], vb[:, 1], 0 * vb[:, 0], 0 * vb[:, 0], 0 * vb[:, 0], vb[:, 2]], -1)
    md = {"robot": _robot_metadata(params, o.joint_names,
                                   "current" if o.kt is not None else "torque")}
    if o.truth:
        md["simulation"] = _simulation_metadata(params, o.model, o.hold, o.kt, sensor,
                                                o.simulation_info)
    md.update(o.metadata or {})
    data = dict(stamp_ns=stamp_ns[keep], log_ns=log_ns[keep], phi=s["phi"][keep],
                dphi=s["dphi"][keep], effort=effort[keep], pose=pose[keep], twist=twist[keep],
                beta=beta[keep], joint_names=tuple(o.joint_names), params=params)
    with atomic_write(path) as fh:
        _write_mcap(fh, data, md, o)
    return path


def stamps_ns(start_ns: int, t) -> np.ndarray:
    """``start_ns + t`` [ns] as int64 (``t`` [s] from the start), each in 0 .. MAX_STAMP_NS.

    Raises:
        OptionError: a time outside the range, naming ``start_ns``, the times and the range.
    """
    start_ns = int(start_ns)
    offset = np.round(np.asarray(t, float) * 1e9)
    lo, hi = start_ns + int(offset.min()), start_ns + int(offset.max())
    if lo < 0 or hi > MAX_STAMP_NS:
        raise OptionError("start_ns", start_ns, f"with the trajectory's times gives stamps from "
                          f"{lo} to {hi} ns; they must lie in [0, {MAX_STAMP_NS}] ns: {_TIMES}")
    return start_ns + offset.astype(np.int64)


def check_sequence(n: int) -> None:
    """``n`` messages per topic get the sequence numbers 0 .. n - 1, which must fit 32 bits."""
    if n - 1 > MAX_SEQUENCE:
        raise OptionError("traj.t", f"<{n} samples>", f"must have at most {MAX_SEQUENCE + 1} "
                          f"samples: a message's sequence number must lie in [0, {MAX_SEQUENCE}] "
                          "(MCAP's unsigned 32-bit sequence)")


def compression_type(name: str):
    """The ``mcap`` writer's compression of a `COMPRESSIONS` name."""
    from mcap.writer import CompressionType

    return {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}[name]


def _write_mcap(fh, d, md, o: WriteOptions) -> None:
    from mcap.writer import Writer

    w = Writer(fh, chunk_size=o.chunk_size, compression=compression_type(o.compression),
               enable_crcs=True, enable_data_crcs=True)
    w.start(profile="ros2" if o.encoding == "cdr" else "", library="mecanum-jax")
    topics = (_cdr_topics if o.encoding == "cdr" else _json_topics)(w, d, o.wheel_tf)
    n = len(d["stamp_ns"])
    log_ns = d["log_ns"].tolist()
    for j in range(n):
        for cid, rows in topics:
            for row in rows(j):
                w.add_message(channel_id=cid, log_time=log_ns[j], publish_time=log_ns[j],
                              sequence=j, data=row)
    for name, rec in md.items():
        w.add_metadata(name, rec)
    w.finish()


def _cdr_topics(w, d, wheel_tf):
    def channel(topic, datatype):
        sid = w.register_schema(name=datatype, encoding="ros2msg", data=msgdef(datatype).encode())
        return w.register_channel(topic=topic, message_encoding="cdr", schema_id=sid,
                                  metadata={"offered_qos_profiles": ""})

    n, names, stamp = len(d["stamp_ns"]), d["joint_names"], d["stamp_ns"]
    js = cdr.joint_state(names).fill(n, stamp=stamp, position=d["phi"], velocity=d["dphi"],
                                     effort=d["effort"])
    od = cdr.odometry().fill(n, stamp=stamp, pose=d["pose"], twist=d["twist"])
    frames = [("odom", "base_link")]
    tfv = {"stamp0": stamp, "tf0": d["pose"]}
    if wheel_tf:
        p = d["params"]
        sx, sy = float(p.sx), float(p.sy)
        for i, (name, (a, b)) in enumerate(zip(names, _WHEEL_XY, strict=True)):
            frames.append(("base_link", _wheel_frame(name)))
            xyz = np.broadcast_to([a * sx, b * sy, 0.0], (n, 3))
            tfv[f"stamp{i + 1}"] = stamp
            tfv[f"tf{i + 1}"] = np.concatenate([xyz, cdr.axle_quaternion(d["phi"][:, i])], -1)
    tf = cdr.tf_message(frames).fill(n, **tfv)
    return [(channel("/joint_states", JOINT_STATE), lambda j: (js[j].tobytes(),)),
            (channel("/odom", ODOMETRY), lambda j: (od[j].tobytes(),)),
            (channel("/tf", TF_MESSAGE), lambda j: (tf[j].tobytes(),))]


def foxglove_schema(name: str) -> bytes:
    """The JSON Schema of ``foxglove.<name>`` shipped with the package."""
    return resources.files("mecanum_jax.logs._write").joinpath("schemas", f"foxglove.{name}.json").read_bytes()


def _json_topics(w, d, wheel_tf):
    def channel(topic, name):
        sid = w.register_schema(name=f"foxglove.{name}", encoding="jsonschema",
                                data=foxglove_schema(name))
        return w.register_channel(topic=topic, message_encoding="json", schema_id=sid)

    names = d["joint_names"]
    sec, nsec = np.divmod(d["stamp_ns"], 1_000_000_000)
    sec, nsec = sec.tolist(), nsec.tolist()
    phi, dphi, eff = d["phi"].tolist(), d["dphi"].tolist(), d["effort"].tolist()
    pose, twist = d["pose"].tolist(), d["twist"].tolist()

    def ts(j):
        return {"sec": sec[j], "nsec": nsec[j]}

    def joints(j):
        msg = {"timestamp": ts(j), "joints": [
            {"name": nm, "position": phi[j][i], "velocity": dphi[j][i], "effort": eff[j][i]}
            for i, nm in enumerate(names)]}
        return (json.dumps(msg).encode(),)

    def xyz(v):
        return {"x": v[0], "y": v[1], "z": v[2]}

    def quat(v):
        return {"x": v[0], "y": v[1], "z": v[2], "w": v[3]}

    def odom(j):
        q = pose[j]
        msg = {"timestamp": ts(j), "frame_id": "odom", "body_frame_id": "base_link",
               "pose": {"position": xyz(q[:3]), "orientation": quat(q[3:])},
               "linear_velocity": xyz(twist[j][:3]), "angular_velocity": xyz(twist[j][3:])}
        return (json.dumps(msg).encode(),)

    def tf(j):
        q = pose[j]
        msg = {"timestamp": ts(j), "parent_frame_id": "odom", "child_frame_id": "base_link",
               "translation": xyz(q[:3]), "rotation": quat(q[3:])}
        return (json.dumps(msg).encode(),)

    return [(channel("/joint_states", "JointStates"), joints),
            (channel("/odom", "Odometry"), odom),
            (channel("/tf", "FrameTransform"), tf)]

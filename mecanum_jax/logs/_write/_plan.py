"""Write an excitation plan as a rosbag2-style MCAP that ``ros2 bag play`` sends to a robot.

Topics (profile ``ros2``, ``ros2msg`` schemas, CDR, zstd chunks with CRCs, as
``ros2 bag record -s mcap`` writes them and [`write_log`][mecanum_jax.logs.write_log] does):

* ``/cmd_vel``: the body velocities to play, at ``rate`` Hz (linear interpolation of the plan's
  samples), as geometry_msgs/msg/TwistStamped with ``header.stamp`` zero and frame
  ``base_link`` (a controller takes a zero stamp as "now"), or plain geometry_msgs/msg/Twist
  with ``cmd_type="twist"``; the last message is a zero twist, so the robot stops;
* ``/plan/joint_states``: what the nominal robot is expected to do (sensor_msgs/msg/JointState:
  wheel angles, rates, torques) stamped on the plan's own clock. Never ``/joint_states``: a
  robot playing the bag must not see it as its own state (play with ``--topics /cmd_vel``).

Metadata: the records given (``plan``: limits, nominal, targets, predicted intervals) and
``robot`` (geometry, joint names). Written through ``atomic_write``; the path is checked first.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Sequence

import numpy as np

from mecanum_jax import OptionError
from mecanum_jax.internal import atomic_write, check_choice, check_output, check_positive

from .._container import _cdr as cdr
from .._container._msgdefs import JOINT_STATE, TWIST, TWIST_STAMPED, msgdef
from ._writer import DEFAULT_JOINTS, DEFAULT_START_NS, compression_type

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    from numpy.typing import ArrayLike

CMD_TYPES = ("twist_stamped", "twist")
"""The message types [`write_plan`][mecanum_jax.logs.write_plan] can write on ``/cmd_vel``:
``geometry_msgs/TwistStamped``
(``"twist_stamped"``, header stamp zero, frame ``base_link``) or plain ``geometry_msgs/Twist``."""
CMD_TOPIC = "/cmd_vel"
PLAN_JOINTS_TOPIC = "/plan/joint_states"


def command_samples(t, v_body, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """The ``/cmd_vel`` times [s] and twists (n, 6) of a plan: ``v_body`` (N, 3) at times ``t``
    (N,) resampled at ``rate`` Hz, then one zero twist a period after the last.

    Raises:
        OptionError: ``rate`` not > 0, or shapes that do not match.
    """
    check_positive("rate", rate)
    t = np.asarray(t, float)
    v = np.asarray(v_body, float)
    if t.ndim != 1 or v.shape != (len(t), 3) or len(t) < 2:
        raise OptionError("v_body", f"<array of shape {v.shape}>", f"must have shape ({len(t)}, 3) "
                          "matching t (at least 2 samples)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise OptionError("v_body", "<array with NaN or inf>", "must be finite")
    tc = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * rate + 1e-9)) + 1) / rate
    vc = np.stack([np.interp(tc, t, v[:, i]) for i in range(3)], axis=1)
    tw = np.zeros((len(tc) + 1, 6))
    tw[:-1, 0], tw[:-1, 1], tw[:-1, 5] = vc[:, 0], vc[:, 1], vc[:, 2]
    return np.append(tc, tc[-1] + 1.0 / rate) - t[0], tw


def write_plan(
    path: str | os.PathLike,
    t: ArrayLike,
    v_body: ArrayLike,
    *,
    dphi: ArrayLike | None = None,
    tau: ArrayLike | None = None,
    rate: float = 50.0,
    cmd_type: str = "twist_stamped",
    joint_names: Sequence[str] = DEFAULT_JOINTS,
    metadata: dict[str, dict[str, str]] | None = None,
    robot: dict[str, str] | None = None,
    start_ns: int = DEFAULT_START_NS,
) -> pathlib.Path:
    """Write a plan's commands (and the nominal robot's expected motion) as an MCAP file.

    Args:
        path: output file (its folder must exist; an existing file is replaced atomically).
        t: (N,) plan time [s].
        v_body: (N, 3) body-frame v_x, v_y [m/s], w_z [rad/s]: the commands.
        dphi: (N, 4) expected wheel rates [rad/s] of the nominal robot, for
            ``/plan/joint_states`` (angles integrated from the rates); None: no such topic.
        tau: (N, 4) the nominal robot's torques [N m] on ``/plan/joint_states``, or None.
        rate: ``/cmd_vel`` rate [Hz].
        cmd_type: 'twist_stamped' (geometry_msgs/msg/TwistStamped, stamp zero, frame
            base_link) or 'twist' (geometry_msgs/msg/Twist).
        joint_names: wheel joint names, order 1 FL, 2 FR, 3 RL, 4 RR.
        metadata: metadata records ``{name: {key: value}}`` (e.g. ``plan``).
        robot: the ``robot`` metadata record (geometry, mass), if any.
        start_ns: log time of the first message [ns since the epoch].

    Returns:
        The path written.

    Raises:
        OptionError: a bad option or array. OutputError: the output cannot be written.
    """
    check_choice("cmd_type", cmd_type, CMD_TYPES)
    if isinstance(joint_names, str) or len(joint_names) != 4 or len(set(joint_names)) != 4:
        raise OptionError("joint_names", joint_names, "must be four distinct names")
    tc, tw = command_samples(t, v_body, rate)
    t = np.asarray(t, float)
    js = None
    if dphi is not None:
        dphi = np.asarray(dphi, float)
        tau = np.zeros_like(dphi) if tau is None else np.asarray(tau, float)
        for name, a in (("dphi", dphi), ("tau", tau)):
            if a.shape != (len(t), 4) or not np.all(np.isfinite(a)):
                raise OptionError(name, f"<array of shape {a.shape}>", f"must be finite, shape ({len(t)}, 4)")
        dt = np.diff(t)[:, None]
        phi = np.concatenate([np.zeros((1, 4)), np.cumsum(0.5 * (dphi[1:] + dphi[:-1]) * dt, axis=0)])
        js = (t - t[0], phi, dphi, tau)
    path = pathlib.Path(path)
    check_output(path)
    md = dict(metadata or {})
    if robot:
        md["robot"] = dict(robot, joints=",".join(joint_names), wheel_order="1 FL, 2 FR, 3 RL, 4 RR")
    with atomic_write(path) as fh:
        _write(fh, tc, tw, js, cmd_type, tuple(joint_names), md, start_ns)
    return path


def _write(fh, tc, tw, js, cmd_type, names, md, start_ns) -> None:
    from mcap.writer import Writer

    w = Writer(fh, chunk_size=1 << 20, compression=compression_type("zstd"), enable_crcs=True,
               enable_data_crcs=True)
    w.start(profile="ros2", library="mecanum-jax")

    def channel(topic, datatype):
        sid = w.register_schema(name=datatype, encoding="ros2msg", data=msgdef(datatype).encode())
        return w.register_channel(topic=topic, message_encoding="cdr", schema_id=sid,
                                  metadata={"offered_qos_profiles": ""})

    stamped = cmd_type == "twist_stamped"
    tmpl = cdr.twist(stamped=stamped, frame_id="base_link")
    n = len(tc)
    fields = {"twist": tw} | ({"stamp": np.zeros(n, np.int64)} if stamped else {})
    cmd = tmpl.fill(n, **fields)
    cmd_ns = start_ns + np.round(tc * 1e9).astype(np.int64)
    events = [(int(cmd_ns[j]), 0, j) for j in range(n)]
    cid = channel(CMD_TOPIC, TWIST_STAMPED if stamped else TWIST)
    chans = {0: (cid, cmd)}
    if js is not None:
        tj, phi, dphi, tau = js
        jns = start_ns + np.round(tj * 1e9).astype(np.int64)
        msg = cdr.joint_state(names).fill(len(tj), stamp=jns, position=phi, velocity=dphi,
                                         effort=tau)
        chans[1] = (channel(PLAN_JOINTS_TOPIC, JOINT_STATE), msg)
        events += [(int(jns[j]), 1, j) for j in range(len(tj))]
    events.sort()
    seq = {0: 0, 1: 0}
    for ns, c, j in events:
        ch, rows = chans[c]
        w.add_message(channel_id=ch, log_time=ns, publish_time=ns, sequence=seq[c],
                      data=rows[j].tobytes())
        seq[c] += 1
    for name, rec in md.items():
        w.add_metadata(name, {str(k): str(v) for k, v in rec.items()})
    w.finish()

"""``ReadOptions``: every setting of [`read_log`][mecanum_jax.logs.read_log], in one frozen dataclass.

The CLI's read flags (``mecanum_jax/cli/_read_flags.py``) are generated from these fields: each
field's ``metadata`` holds its help text (and, where the flag is not ``--field-name``, the flag).
`resolve` turns ``read_log``'s keyword arguments into a checked ``ReadOptions``; it is
where the deprecated ``odom_topic`` keyword becomes ``pose_topic``.

Units (`mecanum_jax.logs._read._units` converts): the position field holds wheel angles in
``position_unit`` ('rad', 'deg' or encoder 'ticks', ``counts_per_rev`` of them per revolution of
the encoder's shaft), the velocity field rates in ``velocity_unit`` ('rad/s', 'rpm', 'rad/min',
'ticks/s', or 'derive': ignore the field and differentiate the positions). ``encoder_side``
says which shaft both fields refer to: 'motor' divides by ``gear_ratio`` (T, motor:wheel) to get
the wheel. ``position_scale`` / ``velocity_scale`` multiply the result (one number or one per
wheel) for any other unit.

NumPy and the checks are imported where used: ``mecanum-jax COMMAND --help`` builds its read
flags from these fields without them.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence

from mecanum_jax import OptionError

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    import numpy as np

EFFORTS = ("auto", "torque", "current", "absent")
POSITION_UNITS = ("rad", "deg", "ticks")
VELOCITY_UNITS = ("rad/s", "rpm", "rad/min", "ticks/s", "derive")
ENCODER_SIDES = ("motor", "wheel")
CLOCKS = ("auto", "header", "log")
RESAMPLE = ("auto", "snap", "linear")
POSE_UPS = ("z", "y", "x")  # the capture frame's axis that points up
POSE_UNITS = ("m", "cm", "mm")  # the capture system's length unit
QUAT_ORDERS = ("xyzw", "wxyz")  # the order the quaternion's components were written in
_CHOICES = {"effort": EFFORTS, "position_unit": POSITION_UNITS, "velocity_unit": VELOCITY_UNITS,
            "encoder_side": ENCODER_SIDES, "clock": CLOCKS, "resample": RESAMPLE,
            "pose_up": POSE_UPS, "pose_unit": POSE_UNITS, "quat_order": QUAT_ORDERS}


def _f(default, help: str, **cli):
    """A field with its CLI help (``cli`` may set ``flag``, ``kind``, ``metavar``)."""
    return dataclasses.field(default=default, metadata={"help": help, **cli})


@dataclasses.dataclass(frozen=True)
class ReadOptions:
    """How [`read_log`][mecanum_jax.logs.read_log] reads a log (every field has a default).

    Attributes:
        topic: the JointState topic (default: ``/joint_states``, else the only one).
        joints: the four wheel joint names in wheel order (1 FL, 2 FR, 3 RL, 4 RR);
            default: recognised from the usual names. Joint states spread over several
            messages (one per joint, or a passive joint in its own) are merged by time.
        position_sign: +1 or -1 for the positions, one or one per wheel.
        velocity_sign: +1 or -1 for the velocities, one or one per wheel.
        effort_sign: +1 or -1 for the efforts, one or one per wheel.
        position_unit: 'rad', 'deg' or 'ticks' (needs ``counts_per_rev``).
        velocity_unit: 'rad/s', 'rpm', 'rad/min', 'ticks/s' (needs ``counts_per_rev``) or
            'derive' (differentiate the positions instead).
        counts_per_rev: encoder counts per revolution of the encoder's shaft, N.
        gear_ratio: motor:wheel gear ratio T (used when ``encoder_side`` is 'motor').
        encoder_side: 'motor' or 'wheel': the shaft the position and velocity fields measure.
        position_scale: extra factor on the positions after the unit (one or one per wheel).
        velocity_scale: extra factor on the velocities after the unit (one or one per wheel).
        effort: 'torque' [N m], 'current' [A] (times ``kt`` when given), 'absent', or 'auto'
            (the ``robot`` metadata's ``effort`` entry, else torque).
        kt: torque constant [N m / A] for ``effort='current'``.
        effort_topic: take the effort from this topic (a JointState or a
            std_msgs/msg/Float64MultiArray in wheel order), held between its messages.
        clock: 'header' (header.stamp), 'log' (log time) or 'auto' (header.stamp when it
            passes the sanity check, else log time with a warning).
        resample: 'snap', 'linear' or 'auto' (snap when the jitter is under 5% of the period).
        max_gap: longest gap [s] filled by interpolation; longer gaps split the log.
        min_duration: shortest usable log (segment) [s].
        pose_topic: the ground-truth topic (geometry_msgs PoseStamped or
            PoseWithCovarianceStamped, nav_msgs/Odometry, tf2_msgs/TFMessage); 'auto' takes
            the only one (TF only when ``pose_frames`` is given); None reads none.
        pose_frames: (parent, child) frame ids of the transform to take from a TFMessage topic.
        imu_topic: sensor_msgs/msg/Imu topic for the yaw rate ('auto': the only one; None: none).
        pose_up: the ground truth frame's axis that points up, 'z', 'y' (the default of some
            motion-capture software) or 'x'; the poses are turned into a z-up frame.
        pose_unit: the ground truth's length unit, 'm', 'cm' or 'mm'.
        quat_order: the order the ground truth's quaternion components were written in the
            message's x, y, z, w fields: 'xyzw' (as they should be) or 'wxyz'.
        require_pose: a log without ground truth is an error (listing the pose-like topics).
        validate_crcs: check every CRC in the file.
        allow_truncated: read a file without its end up to its last whole record.
    """

    topic: str | None = _f(None, "JointState topic (default: /joint_states or the only one)",
                           metavar="TOPIC")
    joints: Sequence[str] | None = _f(None, "wheel joint names in wheel order (default: "
                                            "recognised)", kind="names", metavar="FL,FR,RL,RR")
    position_sign: Sequence[float] | float = _f(1.0, "+1/-1, or one per wheel", kind="signs",
                                                      metavar="SIGN[,SIGN,SIGN,SIGN]")
    velocity_sign: Sequence[float] | float = _f(1.0, "+1/-1, or one per wheel", kind="signs",
                                                      metavar="SIGN[,SIGN,SIGN,SIGN]")
    effort_sign: Sequence[float] | float = _f(1.0, "+1/-1, or one per wheel", kind="signs",
                                                      metavar="SIGN[,SIGN,SIGN,SIGN]")
    position_unit: str = _f("rad", "unit of the position field", choices=POSITION_UNITS)
    velocity_unit: str = _f("rad/s", "unit of the velocity field ('derive': differentiate the "
                                     "positions)", choices=VELOCITY_UNITS)
    counts_per_rev: int | None = _f(None, "encoder counts per revolution of the encoder's shaft "
                                          "(ticks units)", kind="count", metavar="N")
    gear_ratio: float = _f(1.0, "gear ratio motor:wheel (with --encoder-side motor)",
                           kind="positive", metavar="T")
    encoder_side: str = _f("motor", "shaft the position and velocity fields measure",
                           choices=ENCODER_SIDES)
    position_scale: Sequence[float] | float = _f(1.0, "extra factor on the positions (one or "
                                                      "one per wheel)", kind="scales",
                                                 metavar="X[,X,X,X]")
    velocity_scale: Sequence[float] | float = _f(1.0, "extra factor on the velocities (one or "
                                                      "one per wheel)", kind="scales",
                                                 metavar="X[,X,X,X]")
    effort: str = _f("auto", "what the effort field holds", choices=EFFORTS)
    kt: float | None = _f(None, "torque constant [N m/A] for --effort current", kind="positive",
                          metavar="K")
    effort_topic: str | None = _f(None, "take the effort from this (command) topic", metavar="TOPIC")
    clock: str = _f("auto", "timestamps: header.stamp, log time, or auto", choices=CLOCKS)
    resample: str = _f("auto", "snap to the grid or interpolate onto it", choices=RESAMPLE)
    max_gap: float = _f(0.1, "longest gap filled [s]", kind="positive", metavar="SECONDS")
    min_duration: float = _f(1.0, "shortest usable log [s]", kind="nonnegative",
                             metavar="SECONDS")
    pose_topic: str | None = _f("auto", "ground-truth pose topic ('auto': the only one, "
                                        "'none': no ground truth)", kind="topic",
                                metavar="TOPIC|auto|none")
    pose_frames: tuple[str, str] | None = _f(None, "parent and child frame of the ground truth "
                                                   "on a TF topic", kind="frames",
                                             metavar="PARENT,CHILD")
    imu_topic: str | None = _f("auto", "sensor_msgs/msg/Imu topic for the yaw rate ('none': "
                                       "ignore)", kind="topic", metavar="TOPIC|auto|none")
    pose_up: str = _f("z", "ground truth: the capture frame's up axis", flag="--gt-up",
                      choices=POSE_UPS)
    pose_unit: str = _f("m", "ground truth: the capture system's length unit", flag="--gt-unit",
                        choices=POSE_UNITS)
    quat_order: str = _f("xyzw", "ground truth: the order the quaternion components were "
                                 "written in", choices=QUAT_ORDERS)
    require_pose: bool = _f(False, "", cli=False)
    validate_crcs: bool = _f(True, "skip CRC validation", flag="--no-crc", kind="off")
    allow_truncated: bool = _f(False, "read a truncated file up to its last whole record",
                               kind="on")


def resolve(options: ReadOptions | None, kwargs: dict) -> ReadOptions:
    """The [`ReadOptions`][mecanum_jax.logs.ReadOptions] of a ``read_log(path, options, **kwargs)`` call, checked.

    Keywords override fields of ``options``; ``odom_topic`` is a deprecated alias of
    ``pose_topic``.

    Raises:
        OptionError: an unknown keyword or a value outside its allowed range.
    """
    kwargs = dict(kwargs)
    if "odom_topic" in kwargs:
        warnings.warn("read_log(odom_topic=...) is deprecated: use pose_topic=",
                      DeprecationWarning, stacklevel=3)
        topic = kwargs.pop("odom_topic")
        kwargs.setdefault("pose_topic", topic)
    names = {f.name for f in dataclasses.fields(ReadOptions)}
    unknown = sorted(set(kwargs) - names)
    if unknown:
        raise OptionError(unknown[0], kwargs[unknown[0]],
                          "is not a read option; the options are " + ", ".join(sorted(names)))
    if options is not None and not isinstance(options, ReadOptions):
        raise OptionError("options", options, "must be a ReadOptions or None")
    o = dataclasses.replace(options or ReadOptions(), **kwargs)
    check(o)
    return o


def per_wheel(name: str, v, *, signs: bool = False) -> np.ndarray:
    """``v`` (one number or four) as a (4,) float array; signs must be +1 or -1."""
    import numpy as np

    try:
        a = np.asarray(v, float)
        a = np.broadcast_to(a, (4,)).copy() if a.size in (1, 4) else None
    except (TypeError, ValueError):
        a = None
    if a is None or not np.all(np.isfinite(a)) or np.any(a == 0):
        raise OptionError(name, v, "must be one or four finite non-zero numbers")
    if signs and not np.all(np.isin(a, (-1.0, 1.0))):
        raise OptionError(name, v, "must be +1 or -1 per wheel")
    return a


def check(o: ReadOptions) -> None:
    """Check every field of ``o`` (concrete Python values); raises [`OptionError`][mecanum_jax.OptionError]."""
    from mecanum_jax.internal import check_choice, check_int, check_positive

    for name, choices in _CHOICES.items():
        check_choice(name, getattr(o, name), choices)
    if o.joints is not None and (isinstance(o.joints, str) or len(o.joints) != 4
                                 or len(set(o.joints)) != 4):
        raise OptionError("joints", o.joints, "must be four distinct names")
    for name in ("position_sign", "velocity_sign", "effort_sign"):
        per_wheel(name, getattr(o, name), signs=True)
    for name in ("position_scale", "velocity_scale"):
        per_wheel(name, getattr(o, name))
    if o.counts_per_rev is not None:
        check_int("counts_per_rev", o.counts_per_rev, minimum=1)
    ticks = [f"{n}={getattr(o, n)!r}" for n in ("position_unit", "velocity_unit")
             if "ticks" in getattr(o, n)]
    if ticks and o.counts_per_rev is None:
        raise OptionError("counts_per_rev", None, f"is needed for {' and '.join(ticks)} "
                                                  "(CLI: --counts-per-rev N)")
    check_positive("gear_ratio", o.gear_ratio)
    if o.kt is not None:
        check_positive("kt", o.kt)
    check_positive("max_gap", o.max_gap)
    check_positive("min_duration", o.min_duration, allow_zero=True)
    if o.pose_frames is not None and (isinstance(o.pose_frames, str) or len(o.pose_frames) != 2
                                      or not all(isinstance(s, str) and s for s in o.pose_frames)):
        raise OptionError("pose_frames", o.pose_frames, "must be two frame ids (parent, child)")

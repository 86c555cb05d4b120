"""Vectorised CDR encoding of fixed-layout ROS 2 messages (JointState, Odometry, TFMessage).

ROS 2 serialises messages as little-endian CDR (XCDR1): a 4-byte encapsulation header
``00 01 00 00``, then the fields, each aligned to its own size counted from the end of that
header, strings as a uint32 length (including the terminating NUL) and the bytes, sequences as
a uint32 count and the elements. When every string (frame ids, joint names) and every sequence
length is the same from one message to the next, all messages of a topic share one byte
layout: only the numbers change. `Template` builds that layout once and
`Template.fill` writes the numbers of all messages at once with NumPy. mcap-ros2-support's
decoder is the reference the tests check these bytes against.
"""

from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION_LE = b"\x00\x01\x00\x00"


class Template:
    """The byte layout of one message, with named slots for the numbers.

    Attributes:
        buf: the message bytes with zeros in every slot.
        slots: ``name -> (offset, kind, count)``; kind 'time' (int32 sec, uint32 nanosec) or
            'f64' (``count`` float64).
    """

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION_LE)
        self.slots: dict[str, tuple[int, str, int]] = {}

    def _align(self, n: int) -> None:
        self.buf += b"\x00" * ((-(len(self.buf) - 4)) % n)

    def u32(self, v: int) -> None:
        self._align(4)
        self.buf += struct.pack("<I", v)

    def time(self, name: str) -> None:
        self._align(4)
        self.slots[name] = (len(self.buf), "time", 1)
        self.buf += b"\x00" * 8

    def string(self, s: str) -> None:
        b = s.encode("utf-8") + b"\x00"
        self.u32(len(b))
        self.buf += b

    def strings(self, items) -> None:
        self.u32(len(items))
        for s in items:
            self.string(s)

    def f64(self, name: str, n: int, *, sequence: bool = False) -> None:
        if sequence:
            self.u32(n)
        if n:
            self._align(8)
            self.slots[name] = (len(self.buf), "f64", n)
            self.buf += b"\x00" * (8 * n)

    def fill(self, n: int, **values) -> np.ndarray:
        """(n, L) uint8: n messages with ``values[slot]`` written into each slot.

        Args:
            n: number of messages.
            **values: per slot, (n, count) floats for 'f64' slots, or an (n,) int64 of
                nanoseconds since the epoch for 'time' slots.
        """
        out = np.empty((n, len(self.buf)), np.uint8)
        out[:] = np.frombuffer(bytes(self.buf), np.uint8)
        for name, v in values.items():
            off, kind, count = self.slots[name]
            if kind == "time":
                ns = np.asarray(v, np.int64)
                t = np.empty(n, dtype=[("sec", "<i4"), ("nanosec", "<u4")])
                t["sec"], t["nanosec"] = np.divmod(ns, 1_000_000_000)
                out[:, off : off + 8] = t.view(np.uint8).reshape(n, 8)
            else:
                a = np.ascontiguousarray(np.broadcast_to(np.asarray(v, "<f8"), (n, count)))
                out[:, off : off + 8 * count] = a.view(np.uint8).reshape(n, 8 * count)
        return out


def joint_state(names, *, frame_id: str = "", effort: bool = True) -> Template:
    """sensor_msgs/msg/JointState with fixed joint names; slots stamp, position, velocity,
    effort (empty effort sequence when ``effort`` is False)."""
    t = Template()
    t.time("stamp")
    t.string(frame_id)
    t.strings(list(names))
    k = len(names)
    t.f64("position", k, sequence=True)
    t.f64("velocity", k, sequence=True)
    t.f64("effort", k if effort else 0, sequence=True)
    return t


def odometry(frame_id: str = "odom", child_frame_id: str = "base_link") -> Template:
    """nav_msgs/msg/Odometry; slots stamp, pose (x y z qx qy qz qw), pose_cov (36),
    twist (vx vy vz wx wy wz, body frame), twist_cov (36)."""
    t = Template()
    t.time("stamp")
    t.string(frame_id)
    t.string(child_frame_id)
    t.f64("pose", 7)
    t.f64("pose_cov", 36)
    t.f64("twist", 6)
    t.f64("twist_cov", 36)
    return t


def twist(*, stamped: bool = True, frame_id: str = "base_link") -> Template:
    """geometry_msgs/msg/TwistStamped (slots stamp, twist: vx vy vz wx wy wz), or plain
    geometry_msgs/msg/Twist (slot twist) with ``stamped=False``."""
    t = Template()
    if stamped:
        t.time("stamp")
        t.string(frame_id)
    t.f64("twist", 6)
    return t


def tf_message(frames) -> Template:
    """tf2_msgs/msg/TFMessage with one TransformStamped per (parent, child) in ``frames``;
    slots stamp{i} and tf{i} (x y z qx qy qz qw)."""
    t = Template()
    t.u32(len(frames))
    for i, (parent, child) in enumerate(frames):
        t.time(f"stamp{i}")
        t.string(parent)
        t.string(child)
        t.f64(f"tf{i}", 7)
    return t


def yaw_quaternion(beta) -> np.ndarray:
    """(n, 4) quaternions (x, y, z, w) of a rotation by ``beta`` about z."""
    beta = np.asarray(beta, float)
    z = np.zeros_like(beta)
    return np.stack([z, z, np.sin(beta / 2), np.cos(beta / 2)], axis=-1)


def yaw_of(q) -> np.ndarray:
    """Heading [rad] (the rotation about z) of (n, 4) quaternions x, y, z, w; the inverse of
    `yaw_quaternion` for rotations about z."""
    qx, qy, qz, qw = np.asarray(q, float).T
    return np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


def axle_quaternion(phi) -> np.ndarray:
    """(n, 4) quaternions of a wheel turned by ``phi`` about its axle (the body y axis; a
    positive angle rolls the robot forward)."""
    phi = np.asarray(phi, float)
    z = np.zeros_like(phi)
    return np.stack([z, np.sin(phi / 2), z, np.cos(phi / 2)], axis=-1)

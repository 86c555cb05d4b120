"""sensor_msgs/msg/JointState (CDR, or JSON) and foxglove.JointStates (JSON): decoded into groups.

The CDR decoder is vectorised (``_template``): a JointState's byte layout depends only on its
frame id, its joint names and its array lengths, so the messages that share a layout are read
with one gather. A schema whose own fields are not exactly the standard JointState's, and the
messages no template fits, are decoded by mcap-ros2-support's generic decoder, which is the
reference the tests compare against.
"""

from __future__ import annotations

import dataclasses
import struct

import numpy as np

from .._container._records import Channel, McapFile, Messages
from .._errors import LogError
from .._nd import unique
from ._channels import ros2_decoder
from ._template import Layout, decode_same_length, message_starts

ROS_TYPES = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
"""The ROS message types (the ROS 2 and ROS 1 names), in CDR or JSON."""
TYPES = (*ROS_TYPES, "foxglove.JointStates")
"""The message types this codec decodes (the ROS ones and Foxglove's JSON one)."""


@dataclasses.dataclass
class JointGroup:
    """Joint states sharing one list of joint names.

    Attributes:
        index: (n,) positions of these messages in the channel's message order.
        names: the joint names, in message order.
        sec, nanosec: (n,) header stamps.
        position, velocity, effort: (n, k) arrays, k = len(names) or 0 when the message
            leaves that array empty.
    """

    index: np.ndarray
    names: tuple[str, ...]
    sec: np.ndarray
    nanosec: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def _parse(b: bytes) -> Layout | None:
    """Parse one little-endian CDR JointState; None when it is not one we can template."""
    if len(b) < 12 or b[:4] != b"\x00\x01\x00\x00":
        return None
    pos = 12  # encapsulation, sec, nanosec

    def align(p, n):
        return p + (-(p - 4)) % n

    def u32(p):
        p = align(p, 4)
        if p + 4 > len(b):
            raise IndexError
        return struct.unpack_from("<I", b, p)[0], p + 4

    def string(p):
        n, p = u32(p)
        if n < 1 or p + n > len(b) or b[p + n - 1] != 0:
            raise IndexError
        return b[p : p + n - 1].decode("utf-8"), p + n

    try:
        _, pos = string(pos)
        k, pos = u32(pos)
        if k > 1000:
            return None
        names = []
        for _ in range(k):
            s, pos = string(pos)
            names.append(s)
        arrays = []
        for _ in range(3):
            m, pos = u32(pos)
            if m:
                pos = align(pos, 8)
            if pos + 8 * m > len(b):
                return None
            arrays.append((pos, m))
            pos += 8 * m
    except (IndexError, UnicodeDecodeError):
        return None
    if len(b) - pos > 3:  # at most the padding some middlewares append
        return None
    mask = np.ones(len(b), bool)
    mask[4:12] = False
    for off, m in arrays:
        mask[off : off + 8 * m] = False
    return Layout(tuple(names), arrays, mask, len(b))


def decode_joint_states(msgs: Messages, generic=None, fast: bool = True) -> list[JointGroup]:
    """Decode every JointState of one channel.

    Args:
        msgs: the channel's messages (from ``_container/_mcap.py``'s ``scan``).
        generic: ``f(payload bytes) -> decoded message`` for the messages the fast path cannot
            template (mcap-ros2-support's decoder); None raises ``ValueError`` instead.
        fast: False decodes every message with ``generic`` (for schemas that are not the
            standard JointState).

    Returns:
        One `JointGroup` per distinct list of joint names and array lengths, each in
        channel order.
    """
    parts: dict[tuple, list] = {}  # (names, counts) -> [(index, sec, nsec, pos, vel, eff)]
    slow: list[int] = []
    base = 0
    for buf, offs, _ in msgs.segments:
        lens, starts = message_starts(buf, offs)
        idx_all = np.arange(len(offs)) + base
        base += len(offs)
        if not fast:
            slow.extend(idx_all.tolist())
            continue
        for L in unique(lens):
            sel = np.nonzero(lens == L)[0]
            decode_same_length(buf, starts[sel], idx_all[sel], L, parts, slow, _parse)
    if slow:
        if generic is None:
            raise ValueError(f"{len(slow)} JointState messages have a layout the fast decoder "
                             "does not handle")
        _decode_generic(msgs, np.array(sorted(slow)), generic, parts)
    groups = []
    for (names, _), chunks in parts.items():
        cat = [np.concatenate(c) for c in zip(*chunks, strict=True)]
        if np.any(np.diff(cat[0]) < 0):
            order = np.argsort(cat[0], kind="stable")
            cat = [a[order] for a in cat]
        groups.append(JointGroup(cat[0], names, *cat[1:]))
    return groups


def _decode_generic(msgs: Messages, wanted: np.ndarray, generic, parts):
    payloads = msgs.payloads()
    j = 0
    for i, data in enumerate(payloads):
        if j >= len(wanted):
            break
        if i != wanted[j]:
            continue
        j += 1
        m = generic(data)
        names = tuple(m.name)
        k = len(names)

        def arr(v, k=k):
            a = np.asarray(list(v), float)
            return a.reshape(1, len(a)) if len(a) else np.zeros((1, 0))

        pos, vel, eff = arr(m.position), arr(m.velocity), arr(m.effort)
        key = (names, (pos.shape[1], vel.shape[1], eff.shape[1]))
        parts.setdefault(key, []).append((
            np.array([i]), np.array([m.header.stamp.sec], np.int32),
            np.array([m.header.stamp.nanosec], np.uint32), pos, vel, eff))


_STANDARD_FIELDS = ("header", "string[] name", "float64[] position", "float64[] velocity",
                    "float64[] effort")


def is_standard_joint_state(schema_text: bytes) -> bool:
    """Whether a ros2msg schema's own fields are exactly sensor_msgs/msg/JointState's (the
    layout the fast decoder assumes)."""
    own = schema_text.decode("utf-8", "replace").split("\n" + "=" * 10)[0]
    lines = [ln.split("#")[0].split() for ln in own.splitlines()]
    lines = [ln for ln in lines if ln]
    if len(lines) != 5 or lines[0][-1] != "header" or lines[0][0] not in (
            "std_msgs/Header", "std_msgs/msg/Header", "Header"):
        return False
    return all(" ".join(ln) == want for ln, want in zip(lines[1:], _STANDARD_FIELDS[1:],
                                                       strict=True))


def decode(f: McapFile, ch: Channel, path) -> list[JointGroup]:
    """All JointState messages of one channel, as groups (fast CDR, generic or JSON)."""
    msgs = f.messages.get(ch.id)
    if msgs is None or msgs.count == 0:
        return []
    enc = ch.message_encoding
    if enc == "cdr":
        generic = ros2_decoder(f, ch, path)
        try:
            if not is_standard_joint_state(f.schema_of(ch).data):
                return decode_joint_states(msgs, generic, fast=False)
            return decode_joint_states(msgs, generic)
        except (ValueError, TypeError, AttributeError) as e:
            if isinstance(e, LogError):
                raise
            raise LogError(path, f"joint states on {ch.topic!r} do not decode: {e}") from e
    if enc == "json":
        return _decode_json(msgs, ch, path)
    raise LogError(path, f"topic {ch.topic!r} uses message encoding {enc!r}, which this reader "
                         "does not decode (cdr or json)")


def _decode_json(msgs, ch, path) -> list[JointGroup]:
    import json  # here: a CDR log (the usual one) does not load it

    parts: dict = {}
    for i, data in enumerate(msgs.payloads()):
        try:
            m = json.loads(data)
            if "joints" in m:  # foxglove.JointStates
                ts = m["timestamp"]
                sec, nsec = ts["sec"], ts.get("nsec", ts.get("nanosec"))
                names = tuple(j["name"] for j in m["joints"])
                vals = [[j.get(k, np.nan) for j in m["joints"]]
                        for k in ("position", "velocity", "effort")]
            else:  # a ROS-style JointState as JSON
                ts = m["header"]["stamp"]
                sec, nsec = ts["sec"], ts.get("nanosec", ts.get("nsec"))
                names = tuple(m["name"])
                vals = [m.get(k) or [] for k in ("position", "velocity", "effort")]
            arrs = [np.asarray([v], float).reshape(1, -1) if len(v) else np.zeros((1, 0))
                    for v in vals]
        except (ValueError, KeyError, TypeError) as e:
            raise LogError(path, f"message {i} on {ch.topic!r} is not a JSON joint state: {e}"
                           ) from e
        key = (names, tuple(a.shape[1] for a in arrs))
        parts.setdefault(key, []).append((np.array([i]), np.array([sec], np.int64),
                                          np.array([nsec], np.int64), *arrs))
    out = []
    for (names, _), rows in parts.items():
        cat = [np.concatenate(c) for c in zip(*rows, strict=True)]
        out.append(JointGroup(cat[0], names, *cat[1:]))
    return out

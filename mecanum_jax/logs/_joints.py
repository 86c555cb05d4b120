"""Joint-state topics: find them, decode them, and map joint names to the paper's wheel order.

Wheel order is 1 front-left, 2 front-right, 3 rear-left, 4 rear-right. Names are recognised
case-insensitively from their words (split at ``_``, ``-``, ``/``, ``.``, spaces and camelCase):
``front_left_wheel_joint``, ``fl_wheel_joint``, ``wheel_joint_fl``, ``front_left_wheel``,
``FrontLeftWheel``, ``left_front_wheel``, ``wheel_fl``, ``back_right_wheel`` ... Joints that
name no corner (``lidar_joint``) are ignored; a corner claimed by several joints prefers the one
whose name says ``wheel``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import re

import numpy as np

from ._errors import LogError
from ._fast import JointGroup, decode_joint_states
from ._mcap import Channel, McapFile

JOINT_STATE_TYPES = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
FOXGLOVE_JOINT_STATES = "foxglove.JointStates"
WHEELS = ("front-left", "front-right", "rear-left", "rear-right")
_CORNER = {"fl": 0, "lf": 0, "fr": 1, "rf": 1, "rl": 2, "lr": 2, "bl": 2, "lb": 2,
           "rr": 3, "br": 3, "rb": 3}


def _words(name: str) -> list[str]:
    name = re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", name)
    return [w for w in re.split(r"[^A-Za-z0-9]+", name.lower()) if w]


def wheel_of(name: str) -> int | None:
    """Wheel index 0-3 (1 FL, 2 FR, 3 RL, 4 RR minus one) a joint name denotes, or None."""
    words = _words(name)
    for w in words:
        if w in _CORNER:
            return _CORNER[w]
    front = any(w in ("front", "fwd") for w in words)
    rear = any(w in ("rear", "back") for w in words)
    left = "left" in words
    right = "right" in words
    if front == rear or left == right:
        return None
    return (0 if front else 2) + (0 if left else 1)


def map_joints(names, path, joints=None) -> list[int]:
    """Column of each wheel in ``names``.

    Args:
        names: joint names of a message.
        path: for error messages.
        joints: explicit names in wheel order (four), or None to recognise them.

    Raises:
        LogError: a wheel is missing or ambiguous.
    """
    names = list(names)
    if joints is not None:
        missing = [j for j in joints if j not in names]
        if missing:
            raise LogError(path, f"joints {missing} not found; the joint states name {names}")
        return [names.index(j) for j in joints]
    cands = [[] for _ in range(4)]
    for i, n in enumerate(names):
        w = wheel_of(n)
        if w is not None:
            cands[w].append(i)
    cols = []
    for w, c in enumerate(cands):
        if len(c) > 1:
            wheelish = [i for i in c if "wheel" in _words(names[i])]
            c = wheelish if len(wheelish) == 1 else c
        if not c:
            raise LogError(path, f"no {WHEELS[w]} wheel joint among {names}; name them with "
                                 "joints=(FL, FR, RL, RR) (CLI: --joints)")
        if len(c) > 1:
            raise LogError(path, f"several joints could be the {WHEELS[w]} wheel: "
                                 f"{[names[i] for i in c]}; pass joints=(FL, FR, RL, RR)")
        cols.append(c[0])
    return cols


def find_channel(files: list[McapFile], topic: str | None, path, types, what: str) -> str:
    """The topic to read: ``topic`` if given (must exist), else the one of a known type."""
    topics = {}
    for f in files:
        for c in f.channels.values():
            s = f.schema_of(c)
            topics.setdefault(c.topic, s.name if s else "")
    if topic is not None:
        if topic not in topics:
            raise LogError(path, f"topic {topic!r} not found; topics: {_list(topics)}")
        return topic
    found = [t for t, ty in topics.items() if ty in types]
    if not found:
        raise LogError(path, f"no {what} topic ({' or '.join(types)}); topics: {_list(topics)}")
    for pref in ("/joint_states", "/odom"):
        if pref in found:
            return pref
    if len(found) > 1:
        raise LogError(path, f"several {what} topics {found}; choose one with topic=")
    return found[0]


def _list(topics: dict) -> str:
    return ", ".join(f"{t} [{ty or 'no schema'}]" for t, ty in topics.items()) or "none"


@dataclasses.dataclass
class RawJoints:
    """Joint states in message order with the wheels in paper order (NaN where absent).

    Attributes:
        log_ns, stamp_ns: (n,) int64 log times and header stamps [ns]; stamp_bad a reason
            the header stamps are unusable ('' when they look fine per message).
        phi, dphi, effort: (n, 4).
        names: the joint names in wheel order (from the first message).
    """

    log_ns: np.ndarray
    stamp_ns: np.ndarray
    stamp_bad: str
    phi: np.ndarray
    dphi: np.ndarray
    effort: np.ndarray
    names: tuple[str, ...]


def channels_of(f: McapFile, topic: str) -> list[Channel]:
    return [c for c in f.channels.values() if c.topic == topic]


def ros2_decoder(f: McapFile, ch: Channel, path):
    """mcap-ros2-support's decoder for a CDR channel; LogError when it rejects the schema."""
    from mcap.records import Schema as McapSchema
    from mcap_ros2.decoder import DecoderFactory

    s = f.schema_of(ch)
    if s is None or s.encoding != "ros2msg":
        raise LogError(path, f"topic {ch.topic!r} has schema encoding "
                             f"{s.encoding if s else 'none'!r}; only ros2msg CDR is decoded")
    try:
        with contextlib.redirect_stderr(io.StringIO()):  # the parser also prints its error
            dec = DecoderFactory().decoder_for(ch.message_encoding, McapSchema(
                id=s.id, name=s.name, encoding=s.encoding, data=s.data))
    except Exception as e:  # the ros2msg parser raises several types
        raise LogError(path, f"the ROS 2 parser rejects the schema {s.name!r} of "
                             f"{ch.topic!r}: {str(e).splitlines()[0] if str(e) else type(e).__name__}"
                       ) from e
    if dec is None:
        raise LogError(path, f"cannot decode {ch.topic!r} ({ch.message_encoding})")

    def safe(data):
        try:
            return dec(data)
        except Exception as e:
            raise LogError(path, f"a message on {ch.topic!r} does not decode as {s.name}: {e}"
                           ) from e

    return safe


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


def decode_groups(f: McapFile, ch: Channel, path) -> list[JointGroup]:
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


def read_joints(files: list[McapFile], topic: str, path, joints=None) -> RawJoints:
    """Decode ``topic`` from every file (a split bag in order) into wheel order."""
    pieces = []
    names_out = None
    for f in files:
        for ch in channels_of(f, topic):
            groups = decode_groups(f, ch, path)
            if not groups:
                continue
            log_ns = f.messages[ch.id].log_time.astype(np.int64)
            n = len(log_ns)
            phi, dphi, eff = (np.full((n, 4), np.nan) for _ in range(3))
            sec = np.zeros(n, np.int64)
            nsec = np.zeros(n, np.int64)
            for g in groups:
                cols = map_joints(g.names, path, joints)
                if names_out is None:
                    names_out = tuple(g.names[c] for c in cols)
                sec[g.index], nsec[g.index] = g.sec, g.nanosec
                for dst, src in ((phi, g.position), (dphi, g.velocity), (eff, g.effort)):
                    if src.shape[1] == len(g.names):
                        dst[g.index] = src[:, cols]
                    elif src.shape[1]:
                        raise LogError(path, f"joint states on {topic!r} have {src.shape[1]} "
                                             f"values for {len(g.names)} joint names")
            pieces.append((log_ns, sec, nsec, phi, dphi, eff))
    if not pieces:
        raise LogError(path, f"topic {topic!r} has no messages")
    log_ns, sec, nsec, phi, dphi, eff = (np.concatenate(c) for c in zip(*pieces, strict=True))
    bad = ""
    if np.any(nsec >= 1_000_000_000) or np.any(nsec < 0):
        i = int(np.argmax((nsec >= 1_000_000_000) | (nsec < 0)))
        bad = f"header.stamp nanosec = {int(nsec[i])} (>= 1e9) at message {i}"
    elif np.any(sec < 0):
        bad = f"negative header.stamp sec at message {int(np.argmax(sec < 0))}"
    elif np.all(sec == 0) and np.all(nsec == 0):
        bad = "header.stamp is zero in every message"
    return RawJoints(log_ns, sec * 1_000_000_000 + nsec, bad, phi, dphi, eff, names_out)

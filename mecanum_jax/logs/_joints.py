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
import re

import numpy as np

from ._errors import LogError
from ._fast import JointGroup, decode_joint_states
from ._mcap import Channel, McapFile
from ._nd import median

JOINT_STATE_TYPES = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
FOXGLOVE_JOINT_STATES = "foxglove.JointStates"
WHEELS = ("front-left", "front-right", "rear-left", "rear-right")
_CORNER = {"fl": 0, "lf": 0, "fr": 1, "rf": 1, "rl": 2, "lr": 2, "bl": 2, "lb": 2,
           "rr": 3, "br": 3, "rb": 3}


def _words(name: str) -> list[str]:
    name = re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", name)
    return [w for w in re.split(r"[^A-Za-z0-9]+", name.lower()) if w]


def wheel_of(name: str) -> int | None:
    """Wheel index 0-3 (1 FL, 2 FR, 3 RL, 4 RR minus one) a joint name denotes, or None.

    Args:
        name: a joint name (``front_left_wheel_joint``, ``fl_wheel_joint``, ``wheel_fl``, ...).

    Returns:
        0 for front-left, 1 front-right, 2 rear-left, 3 rear-right; None for a name that
        denotes no wheel (or an ambiguous one).
    """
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
                                 f"{[names[i] for i in c]}; pass joints=(FL, FR, RL, RR) (CLI: "
                                 "--joints FL,FR,RL,RR)")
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
        raise LogError(path, f"several {what} topics {found}; choose one with topic= (CLI: --topic)")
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
        names: the joint names in wheel order.
        notes: one-line warnings about how the messages were merged.
    """

    log_ns: np.ndarray
    stamp_ns: np.ndarray
    stamp_bad: str
    phi: np.ndarray
    dphi: np.ndarray
    effort: np.ndarray
    names: tuple[str, ...]
    notes: list[str] = dataclasses.field(default_factory=list)


def channels_of(f: McapFile, topic: str) -> list[Channel]:
    return [c for c in f.channels.values() if c.topic == topic]


def ros2_decoder(f: McapFile, ch: Channel, path):
    """mcap-ros2-support's decoder for a CDR channel, built on its first message (the fast
    decoders of ``_fast`` leave most logs without one: ``log-info`` then imports neither mcap
    nor mcap-ros2-support); LogError when the schema is not ros2msg (at once) or the parser
    rejects it (at the first message it is needed for)."""
    s = f.schema_of(ch)
    if s is None or s.encoding != "ros2msg":
        raise LogError(path, f"topic {ch.topic!r} has schema encoding "
                             f"{s.encoding if s else 'none'!r}; only ros2msg CDR is decoded")
    built = []

    def lazy(data):
        if not built:
            built.append(_ros2_decoder(s, ch, path))
        return built[0](data)

    return lazy


def _ros2_decoder(s, ch: Channel, path):
    from mcap.records import Schema as McapSchema
    from mcap_ros2.decoder import DecoderFactory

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


def read_joints(files: list[McapFile], topic: str, path, joints=None) -> RawJoints:
    """Decode ``topic`` from every file (a split bag in order) into wheel order.

    Joint states are merged by joint name and time: messages that name no wheel (a passive
    joint such as a lidar's, in its own messages) are ignored, and wheels published in
    separate messages (one per joint) are put together by time, see :func:`merge_wheels`.
    """
    pieces = []  # per (file, channel): (log_ns of its messages, groups)
    for f in files:
        for ch in channels_of(f, topic):
            groups = decode_groups(f, ch, path)
            if groups:
                pieces.append((f.messages[ch.id].log_time.astype(np.int64), groups))
    if not pieces:
        raise LogError(path, f"topic {topic!r} has no messages")
    union = list(dict.fromkeys(n for _, gs in pieces for g in gs for n in g.names))
    wheel_names = tuple(union[c] for c in map_joints(union, path, joints))
    for _, gs in pieces:
        for g in gs:
            for src in (g.position, g.velocity, g.effort):
                if src.shape[1] and src.shape[1] != len(g.names):
                    raise LogError(path, f"joint states on {topic!r} have {src.shape[1]} values "
                                         f"for {len(g.names)} joint names")
    together = all(set(wheel_names) <= set(g.names) for _, gs in pieces for g in gs
                   if set(wheel_names) & set(g.names))
    notes = []
    if together:
        rows = [_rows_of(log_ns, gs, wheel_names, range(4)) for log_ns, gs in pieces]
        log_ns, sec, nsec, phi, dphi, eff = (np.concatenate(c) for c in zip(*rows, strict=True))
    else:
        per_wheel = []
        for w in range(4):
            rows = [_rows_of(log_ns, gs, wheel_names, [w]) for log_ns, gs in pieces]
            per_wheel.append([np.concatenate(c) for c in zip(*rows, strict=True)])
        log_ns, sec, nsec, phi, dphi, eff, notes = merge_wheels(per_wheel, path)
    if len(log_ns) == 0:
        raise LogError(path, f"topic {topic!r} has no message with the wheel joints")
    return RawJoints(log_ns, sec * 1_000_000_000 + nsec, _stamp_problem(sec, nsec), phi, dphi,
                     eff, wheel_names, notes)


def _rows_of(log_ns, groups, wheel_names, wheels):
    """(log_ns, sec, nsec, phi, dphi, effort) of the messages of ``groups`` that carry the
    ``wheels``' joints, in message order; the arrays have one column per wheel in ``wheels``."""
    parts = []
    want = [wheel_names[w] for w in wheels]
    for g in groups:
        if not set(want) <= set(g.names):
            continue
        cols = [g.names.index(n) for n in want]
        vals = [src[:, cols] if src.shape[1] else np.full((len(g.index), len(cols)), np.nan)
                for src in (g.position, g.velocity, g.effort)]
        parts.append((g.index, log_ns[g.index], g.sec.astype(np.int64),
                      g.nanosec.astype(np.int64), *vals))
    if not parts:
        k = len(wheels)
        return (np.zeros(0, np.int64),) * 3 + (np.zeros((0, k)),) * 3
    cat = [np.concatenate(c) for c in zip(*parts, strict=True)]
    if np.all(np.diff(cat[0]) > 0):
        return tuple(cat[1:])
    order = np.argsort(cat[0], kind="stable")
    return tuple(a[order] for a in cat[1:])


def merge_wheels(per_wheel, path):
    """Wheels published in separate messages, put on one timeline.

    The wheel with the most messages gives the timeline (its log times and header stamps);
    another wheel whose messages have the same times (within 1% of the period) is taken
    as it is, else it is interpolated linearly onto the timeline (NaN outside its own span).
    Header stamps are the time base when they are usable, else log times.
    """
    ref = max(range(4), key=lambda w: (len(per_wheel[w][0]), -w))
    log_r, sec_r, nsec_r = per_wheel[ref][:3]
    if len(log_r) < 2:
        raise LogError(path, "the wheel joints have fewer than 2 messages each")

    def stamps(w):  # header stamps of wheel w, or None when unusable
        _, sc, ns = per_wheel[w][:3]
        st = sc * 1_000_000_000 + ns
        return st if _stamp_problem(sc, ns) == "" and np.all(np.diff(st) > 0) else None

    use_stamp = all(stamps(w) is not None for w in range(4))
    t_ref = stamps(ref) if use_stamp else log_r
    tol = 0.01 * median(np.diff(t_ref))
    out = [np.full((len(t_ref), 4), np.nan) for _ in range(3)]
    moved = []
    for w in range(4):
        t_w = stamps(w) if use_stamp else per_wheel[w][0]
        vals = per_wheel[w][3:]
        if len(t_w) == len(t_ref) and np.all(np.abs(t_w - t_ref) <= tol):
            for o, v in zip(out, vals, strict=True):
                o[:, w] = v[:, 0]
            continue
        moved.append(w + 1)
        order = np.argsort(t_w, kind="stable")
        t_w = t_w[order].astype(float)
        inside = (t_ref >= t_w[0]) & (t_ref <= t_w[-1])
        for o, v in zip(out, vals, strict=True):
            col = v[order, 0]
            ok = np.isfinite(col)
            if ok.sum() >= 2:
                o[inside, w] = np.interp(t_ref[inside].astype(float), t_w[ok], col[ok])
    notes = [f"the wheel joints come in separate messages: wheel(s) {moved} interpolated onto "
             f"the times of wheel {ref + 1}"] if moved else []
    return (log_r, sec_r, nsec_r, *out, notes)


def _stamp_problem(sec, nsec) -> str:
    """Why header stamps are unusable ('' when they look fine per message)."""
    if np.any(nsec >= 1_000_000_000) or np.any(nsec < 0):
        i = int(np.argmax((nsec >= 1_000_000_000) | (nsec < 0)))
        return f"header.stamp nanosec = {int(nsec[i])} (>= 1e9) at message {i}"
    if np.any(sec < 0):
        return f"negative header.stamp sec at message {int(np.argmax(sec < 0))}"
    if np.all(sec == 0) and np.all(nsec == 0):
        return "header.stamp is zero in every message"
    return ""

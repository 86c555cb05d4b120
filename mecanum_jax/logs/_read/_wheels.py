"""Wheel joints: map joint names to the paper's wheel order, and merge the joint states into it.

Wheel order is 1 front-left, 2 front-right, 3 rear-left, 4 rear-right. Names are recognised
case-insensitively from their words (split at ``_``, ``-``, ``/``, ``.``, spaces and camelCase):
``front_left_wheel_joint``, ``fl_wheel_joint``, ``wheel_joint_fl``, ``front_left_wheel``,
``FrontLeftWheel``, ``left_front_wheel``, ``wheel_fl``, ``back_right_wheel`` ... Joints that
name no corner (``lidar_joint``) are ignored; a corner claimed by several joints prefers the one
whose name says ``wheel``.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from .._codecs._channels import channels_of, find_channel
from .._codecs._joint_state import decode
from .._codecs._registry import types_of
from .._container._records import McapFile
from .._errors import LogError
from .._nd import median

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


@dataclasses.dataclass
class RawJoints:
    """Joint states in message order with the wheels in paper order (NaN where absent).

    Attributes:
        log_ns, stamp_ns: (n,) int64 log times and header stamps [ns]; stamp_bad a reason
            the header stamps are unusable ('' when they look fine per message).
        phi, dphi, effort: (n, 4).
        names: the joint names in wheel order.
        notes: one-line warnings about how the messages were merged.
        topic: the joint-state topic.
    """

    log_ns: np.ndarray
    stamp_ns: np.ndarray
    stamp_bad: str
    phi: np.ndarray
    dphi: np.ndarray
    effort: np.ndarray
    names: tuple[str, ...]
    notes: list[str] = dataclasses.field(default_factory=list)
    topic: str = ""


def read_wheels(files: list[McapFile], o, path) -> RawJoints:
    """The joint states of the log's joint-state topic (``o.topic``, else the one of a
    joint-state type), in wheel order.

    Raises:
        LogError: no such topic, no wheel joints, or fewer than 2 messages.
    """
    topic = find_channel(files, o.topic, path, types_of("joint_state"), "joint-state")
    raw = read_joints(files, topic, path, o.joints)
    if len(raw.log_ns) < 2:
        raise LogError(path, f"topic {topic!r} has only {len(raw.log_ns)} message")
    raw.topic = topic
    return raw


def read_joints(files: list[McapFile], topic: str, path, joints=None) -> RawJoints:
    """Decode ``topic`` from every file (a split bag in order) into wheel order.

    Joint states are merged by joint name and time: messages that name no wheel (a passive
    joint such as a lidar's, in its own messages) are ignored, and wheels published in
    separate messages (one per joint) are put together by time, see `merge_wheels`.
    """
    pieces = []  # per (file, channel): (log_ns of its messages, groups)
    for f in files:
        for ch in channels_of(f, topic):
            groups = decode(f, ch, path)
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

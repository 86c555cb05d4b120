"""Channels of a scanned log, whatever their message type: find a topic, list its channels, and
build mcap-ros2-support's generic decoder for one (what every codec falls back to)."""

from __future__ import annotations

import contextlib
import io

from .._container._records import Channel, McapFile
from .._errors import LogError


def topic_types(files: list[McapFile]) -> dict[str, str]:
    """Topic -> the name of its schema ('' for a schemaless channel), in first-seen order."""
    out = {}
    for f in files:
        for c in f.channels.values():
            s = f.schema_of(c)
            out.setdefault(c.topic, s.name if s else "")
    return out


def find_channel(files: list[McapFile], topic: str | None, path, types, what: str) -> str:
    """The topic to read: ``topic`` if given (must exist), else the one of a known type."""
    topics = topic_types(files)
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


def channels_of(f: McapFile, topic: str) -> list[Channel]:
    """The channels of ``topic`` in one file."""
    return [c for c in f.channels.values() if c.topic == topic]


def ros2_decoder(f: McapFile, ch: Channel, path):
    """mcap-ros2-support's decoder for a CDR channel, built on its first message (the fast
    decoders of ``_template`` leave most logs without one: ``log-info`` then imports neither mcap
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

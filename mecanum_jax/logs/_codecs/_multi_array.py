"""std_msgs/msg/Float64MultiArray (or any ``*MultiArray``, CDR): four efforts per message.

An effort topic that is not a JointState carries the four wheels' efforts in wheel order; it
is decoded message by message with mcap-ros2-support's generic decoder.
"""

from __future__ import annotations

import numpy as np

from .._container._records import Channel, McapFile
from .._errors import LogError
from ._channels import ros2_decoder


def is_multi_array(type_name: str, ch: Channel) -> bool:
    """Whether a channel of type ``type_name`` is a CDR multi-array this codec decodes."""
    return type_name.endswith("MultiArray") and ch.message_encoding == "cdr"


def wheel_values(f: McapFile, ch: Channel, path, topic: str):
    """``(log_ns, (n, 4) values)`` of one channel, or None when it has no messages.

    Raises:
        LogError: a message does not carry 4 values.
    """
    dec = ros2_decoder(f, ch, path)
    msgs = f.messages.get(ch.id)
    if msgs is None:
        return None
    rows = [np.asarray(list(dec(d).data), float) for d in msgs.payloads()]
    if any(len(r) != 4 for r in rows):
        raise LogError(path, f"{topic!r} must carry 4 values (wheel order) per message")
    return msgs.log_time.astype(np.int64), np.array(rows).reshape(-1, 4)

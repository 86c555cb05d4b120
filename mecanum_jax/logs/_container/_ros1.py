"""ROS 1 bags (``.bag``), read directly through the ``rosbags`` package (the ``ros1`` extra).

Each message is converted to ROS 2 CDR the way ``rosbags-convert`` does it (the ROS 1 header's
``seq`` is dropped, so the types are the ROS 2 ones), and the whole bag becomes an in-memory
MCAP that `mecanum_jax.logs._container._mcap.scan` reads like any other: every later stage (joint
states, ground truth, clocks) is the same for ROS 1 and ROS 2 logs.
"""

from __future__ import annotations

import io
import os

from .._errors import LogError

ROS1_MAGIC = b"#ROSBAG V2.0\n"
EXTRA_HINT = "reading ROS 1 bags needs the optional rosbags package: pip install 'mecanum-jax[ros1]'"


def is_ros1(head: bytes) -> bool:
    """Whether a file that starts with ``head`` is a ROS 1 bag (``#ROSBAG V2.0``)."""
    return head.startswith(ROS1_MAGIC)


def ros1_to_mcap(path: str | os.PathLike) -> bytes:
    """The MCAP bytes (profile ros2, CDR) of a ROS 1 bag's messages, in log-time order.

    Raises:
        LogError: rosbags is missing (the message names the extra), or the bag cannot be read.
    """
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise LogError(path, EXTRA_HINT) from None
    import pathlib

    from mcap.writer import CompressionType, Writer

    out = io.BytesIO()
    try:
        with AnyReader([pathlib.Path(path)]) as reader:
            ros2_header = get_typestore(Stores.ROS2_FOXY).fielddefs["std_msgs/msg/Header"]
            store = get_typestore(Stores.EMPTY)
            store.register({**reader.typestore.fielddefs, "std_msgs/msg/Header": ros2_header})
            w = Writer(out, compression=CompressionType.NONE)
            w.start(profile="ros2", library="mecanum-jax (rosbags, ROS 1)")
            channels = {}
            for c in reader.connections:
                key = (c.topic, c.msgtype)
                if key not in channels:
                    text = store.generate_msgdef(c.msgtype, ros_version=2)[0]
                    sid = w.register_schema(name=c.msgtype, encoding="ros2msg", data=text.encode())
                    channels[key] = w.register_channel(topic=c.topic, message_encoding="cdr",
                                                       schema_id=sid)
            seq: dict[int, int] = {}
            for c, t_ns, raw in reader.messages():
                cid = channels[(c.topic, c.msgtype)]
                seq[cid] = seq.get(cid, -1) + 1
                w.add_message(channel_id=cid, log_time=int(t_ns), publish_time=int(t_ns),
                              sequence=seq[cid], data=bytes(store.ros1_to_cdr(raw, c.msgtype)))
            w.finish()
    except LogError:
        raise
    except Exception as e:  # rosbags raises its own reader and serde errors
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise LogError(path, f"cannot read the ROS 1 bag: {msg}") from e
    return out.getvalue()

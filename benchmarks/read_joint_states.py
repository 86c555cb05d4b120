"""Decoding speed of sensor_msgs/msg/JointState from MCAP: our chunk reader and vectorised
decoder against mcap-ros2-support's generic decoder, in the same run.

    python benchmarks/read_joint_states.py [--minutes 10] [--rate 1000] [--generic 30000]

Writes a JointState-only log (zstd chunks, four wheel joints) to a temporary directory, then
times (median of --repeat runs): our ``scan`` + ``decode_joint_states`` (messages/s), the whole
``read_log`` (with checks and gridding), the mcap reader's record iteration alone, and
mcap-ros2-support's decoding of the first ``--generic`` messages.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import tempfile
import time

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory

from mecanum_jax.logs import DEFAULT_JOINTS, read_log
from mecanum_jax.logs._codecs._joint_state import decode_joint_states
from mecanum_jax.logs._container import _cdr as cdr
from mecanum_jax.logs._container._mcap import scan
from mecanum_jax.logs._container._msgdefs import JOINT_STATE, msgdef


def write(path: pathlib.Path, n: int, rate: float) -> None:
    t = np.arange(n) / rate
    phi = np.stack([np.sin(t + i) for i in range(4)], -1)
    rows = cdr.joint_state(DEFAULT_JOINTS).fill(
        n, stamp=1_700_000_000 * 10**9 + np.round(t * 1e9).astype(np.int64),
        position=phi, velocity=np.cos(phi), effort=0.01 * phi)
    ns = (1_700_000_000 * 10**9 + np.round(t * 1e9).astype(np.int64)).tolist()
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="benchmark")
        sid = w.register_schema(JOINT_STATE, "ros2msg", msgdef(JOINT_STATE).encode())
        cid = w.register_channel("/joint_states", "cdr", sid)
        for j in range(n):
            w.add_message(cid, ns[j], rows[j].tobytes(), ns[j], j)
        w.finish()


def timed(fn, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--generic", type=int, default=30000, help="messages for the generic decoder")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    n = int(a.minutes * 60 * a.rate)
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / "js.mcap"
        t0 = time.perf_counter()
        write(path, n, a.rate)
        print(f"wrote {n} JointState messages ({path.stat().st_size / 1e6:.1f} MB) in "
              f"{time.perf_counter() - t0:.1f} s")

        def ours():
            m = scan(path)
            (cid,) = m.messages
            (g,) = decode_joint_states(m.messages[cid])
            assert g.position.shape == (n, 4)

        t_ours = timed(ours, a.repeat)
        t_read = timed(lambda: read_log(path), a.repeat)

        def records():
            with open(path, "rb") as fh:
                k = 0
                for _ in make_reader(fh).iter_messages():
                    k += 1
                    if k == a.generic:
                        break

        def generic():
            with open(path, "rb") as fh:
                r = make_reader(fh, decoder_factories=[DecoderFactory()])
                for k, _ in enumerate(r.iter_decoded_messages()):
                    if k + 1 == a.generic:
                        break

        t_rec = timed(records, a.repeat)
        t_gen = timed(generic, a.repeat)
        m = min(n, a.generic)
        print(f"ours, scan + decode_joint_states: {n / t_ours:12,.0f} msgs/s ({t_ours:.3f} s)")
        print(f"ours, read_log (checks, grid):    {n / t_read:12,.0f} msgs/s ({t_read:.3f} s)")
        print(f"mcap record iteration only:       {m / t_rec:12,.0f} msgs/s ({m} msgs)")
        print(f"mcap-ros2-support decoding:       {m / t_gen:12,.0f} msgs/s ({m} msgs)")
        print(f"speed-up over mcap-ros2-support:  {(n / t_ours) / (m / t_gen):12,.1f}x")


if __name__ == "__main__":
    main()

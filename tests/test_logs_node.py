"""Independent reader: our files decoded by the TypeScript MCAP and ROS 2 CDR libraries.

Runs when ``node`` and ``npm`` are available (as in CI): installs ``tests/node`` (pinned by its
package-lock.json) into a cache directory once, then reads every message of our logs with
``@mcap/core`` (stream reader with CRC validation, and the indexed reader), ``@mcap/support``
(zstd/lz4) and ``@foxglove/rosmsg`` + ``@foxglove/rosmsg2-serialization`` (CDR), and compares
per-topic counts with our summary and decoded values with ``read_log``. Skips, with the
reason, when node, npm or the npm registry is unavailable.
"""

import hashlib
import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

import mecanum_jax as mj
from mecanum_jax.logs import Sensor, read_log, simulate_log, write_log
from mecanum_jax.logs._container._mcap import scan

NODE_DIR = pathlib.Path(__file__).parent / "node"
DATA = pathlib.Path(__file__).parents[1] / "data"


@pytest.fixture(scope="module")
def node_reader(tmp_path_factory):
    node, npm = shutil.which("node"), shutil.which("npm")
    if not node or not npm:
        pytest.skip("node/npm not installed: independent TypeScript reader not run")
    lock = (NODE_DIR / "package-lock.json").read_bytes()
    tag = hashlib.sha256(lock + (NODE_DIR / "package.json").read_bytes()).hexdigest()[:12]
    base = pathlib.Path(os.environ.get("MECANUM_NODE_CACHE",
                                       pathlib.Path.home() / ".cache" / "mecanum-jax-node"))
    cache = base / tag
    if not (cache / "node_modules" / "@mcap" / "core").is_dir():
        try:
            cache.mkdir(parents=True, exist_ok=True)
        except OSError:  # no writable home: install for this session only
            cache = tmp_path_factory.mktemp("node") / tag
            cache.mkdir()
        for f in ("package.json", "package-lock.json"):
            shutil.copy(NODE_DIR / f, cache / f)
        try:
            r = subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--ignore-scripts",
                                "--fetch-retries=1", "--fetch-retry-mintimeout=2000",
                                "--fetch-retry-maxtimeout=5000"],
                               cwd=cache, capture_output=True, text=True, timeout=300)
        except subprocess.TimeoutExpired:
            pytest.skip("npm ci timed out (registry unreachable?)")
        if r.returncode != 0:
            lines = (r.stderr or r.stdout).strip().splitlines()
            why = next((ln for ln in lines if "npm error" in ln and "log of this run" not in ln),
                       lines[-1] if lines else "")
            pytest.skip(f"npm ci failed (registry unreachable?): {why}")
    shutil.copy(NODE_DIR / "check.js", cache / "check.js")

    def run(*paths):
        r = subprocess.run([node, str(cache / "check.js"), *map(str, paths)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout)

    return run


@pytest.fixture(scope="module")
def our_logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("node")
    f, traj = simulate_log(d / "paper.mcap", duration=1.5, seed=2)
    out = [f]
    out.append(write_log(d / "paper_json.mcap", traj, mj.ModelParams.paper(), encoding="json"))
    out.append(write_log(d / "paper_lz4.mcap", traj, mj.ModelParams.paper(), compression="lz4",
                         sensor=Sensor.realistic(), chunk_size=32 * 1024))
    out.append(simulate_log(d / "rolling.mcap", duration=1.5, model="rolling",
                            excitation="turn")[0])
    out += sorted(DATA.glob("*.mcap"))
    return out


def test_node_reads_our_logs(node_reader, our_logs):
    results = node_reader(*our_logs)
    assert len(results) == len(our_logs)
    for path, res in zip(our_logs, results, strict=True):
        m = scan(path)
        ours = {c.topic: m.messages[c.id].count for c in m.channels.values()}
        assert res["counts"] == ours, path
        assert res["statistics"] == ours and res["indexedCounts"] == ours, path
        assert res["indexedOrdered"]
        assert res["metadata"] == ["robot", "simulation"]
        lg = read_log(path)
        first, last = res["first"]["/joint_states"], res["last"]["/joint_states"]
        if "joints" in first:  # foxglove.JointStates (json)
            pos = [[j["position"] for j in msg["joints"]] for msg in (first, last)]
            eff = [[j["effort"] for j in msg["joints"]] for msg in (first, last)]
        else:
            assert res["header"]["profile"] == "ros2"
            pos = [first["position"], last["position"]]
            eff = [first["effort"], last["effort"]]
        if "lz4" in path.name or "noisy" in path.name:
            continue  # dropped messages are filled in read_log; counts were checked above
        np.testing.assert_array_equal(np.array(pos), lg.phi[[0, -1]])
        np.testing.assert_array_equal(np.array(eff), lg.tau[[0, -1]])

"""Opening what a user points at: one MCAP file, a rosbag2 bag directory of split files, or a
ROS 1 ``.bag`` file (converted in memory by `mecanum_jax.logs._container._ros1`, the ``ros1`` extra).

A rosbag2 bag is a directory with ``metadata.yaml`` and one or several storage files
(``name_0.mcap``, ``name_1.mcap``, ... when ``ros2 bag record`` splits by size or duration).
SQLite bags (``.db3``, the default storage before ROS 2 Iron) are not read: the error says how to
convert them.
"""

from __future__ import annotations

import os
import re

from .._errors import LogError
from ._mcap import scan
from ._records import McapFile
from ._ros1 import is_ros1, ros1_to_mcap

SQLITE_MAGIC = b"SQLite format 3\x00"
CONVERT_HINT = ("convert it to MCAP with `ros2 bag convert -i BAG -o out.yaml`, where out.yaml "
                "holds `output_bags: [{uri: BAG_mcap, storage_id: mcap, all_topics: true}]`")
# os.path, not pathlib, in what every read runs: pathlib (with urllib.parse) is 8 ms of the
# start-up of `mecanum-jax log-info`, which imports no JAX to answer quickly


def _natural(p: str):
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", os.path.basename(p))]


def _yaml_files(meta: str) -> tuple[str | None, list[str]]:
    """storage_identifier and relative_file_paths of a rosbag2 metadata.yaml (no YAML dep)."""
    with open(meta, errors="replace") as fh:
        text = fh.read()
    m = re.search(r"^\s*storage_identifier:\s*['\"]?([\w-]+)", text, re.M)
    storage = m.group(1) if m else None
    files = []
    m = re.search(r"^(\s*)relative_file_paths:\s*\n((?:\1\s*-\s*.*\n?)*)", text, re.M)
    if m:
        files = [re.sub(r"^\s*-\s*", "", ln).strip().strip("'\"")
                 for ln in m.group(2).splitlines() if ln.strip()]
    return storage, files


def _clean(path: str | os.PathLike) -> str:
    """The path as ``str(pathlib.Path(path))`` writes it: no trailing or repeated separator,
    no ``.`` component."""
    p = os.fspath(path)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if os.altsep:  # Windows: either separator
        p = p.replace(os.sep, "/")
    lead = "/" if p.startswith("/") else ""
    parts = [c for c in p.split("/") if c not in ("", ".")]
    return lead + "/".join(parts) or ("/" if lead else ".")


def bag_files(path: str | os.PathLike) -> list[str]:
    """The MCAP files of ``path`` (a file, a bag directory or its metadata.yaml), in order.

    Raises:
        LogError: missing path, a SQLite bag, a bag without MCAP files or with missing splits.
    """
    p = _clean(path)
    if os.path.basename(p) == "metadata.yaml" and os.path.isfile(p):
        p = os.path.dirname(p) or "."
    if not os.path.exists(p):
        raise LogError(p, "no such file or directory")
    if os.path.isfile(p):
        if p.endswith(".db3") or _head(p) == SQLITE_MAGIC:
            raise LogError(p, f"this is a SQLite (.db3) rosbag2 file, not MCAP; {CONVERT_HINT}")
        return [p]
    import glob  # here: a file (the usual log) does not load it

    meta = os.path.join(p, "metadata.yaml")
    storage, listed = _yaml_files(meta) if os.path.isfile(meta) else (None, [])
    if storage == "sqlite3" or glob.glob(os.path.join(glob.escape(p), "*.db3")):
        raise LogError(p, f"this is a SQLite (.db3) rosbag2 bag, not MCAP; {CONVERT_HINT}")
    if listed:
        files = [_clean(os.path.join(p, f)) for f in listed]
        missing = [os.path.basename(f) for f in files if not os.path.isfile(f)]
        if missing:
            raise LogError(p, f"bag lists files that are missing: {', '.join(missing)}")
    else:
        files = sorted(glob.glob(os.path.join(glob.escape(p), "*.mcap")), key=_natural)
        if len(files) > 1 and not os.path.isfile(meta):
            raise LogError(p, f"directory holds {len(files)} .mcap files but no metadata.yaml, "
                              "so it is not one rosbag2 bag; pass one file")
    if not files:
        raise LogError(p, "directory holds no .mcap files (not a rosbag2 MCAP bag)")
    return files


def _head(p: str) -> bytes:
    with open(p, "rb") as fh:
        return fh.read(16)


def open_source(path, *, validate_crcs: bool = True,
                allow_truncated: bool = False) -> list[McapFile]:
    """Scan every MCAP file of a file or bag directory (see `bag_files`); a ROS 1 bag
    is converted to MCAP in memory first."""
    out = []
    for f in bag_files(path):
        data = ros1_to_mcap(f) if is_ros1(_head(f)) else None
        out.append(scan(f, validate_crcs=validate_crcs, allow_truncated=allow_truncated,
                        data=data))
    return out

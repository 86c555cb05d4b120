"""The output folder of a study: chunk files that carry the hash of their settings.

``DIR/study.json`` names the settings and their hash; every ``DIR/chunks/chunk_NNNNN.npz``
carries the same hash (``settings_hash``), so a rerun never mixes studies, also when
``study.json`` is gone: chunks computed with other settings are refused with a message naming
the folder, a chunk that cannot be read (truncated, corrupt) is recomputed with a warning.
Every file is written atomically (``mecanum_jax.internal.atomic_write``); with several hosts
only process 0 writes.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import warnings
import zipfile

import jax
import numpy as np

from mecanum_jax import OptionError
from mecanum_jax.internal import atomic_write, write_text

HASH_KEY = "settings_hash"


class StudyWarning(UserWarning):
    """Something about a study's output folder that the user should know (a chunk recomputed)."""


def settings_hash(settings: dict) -> str:
    """A short stable hash of the settings (JSON with sorted keys)."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _differences(old: dict, new: dict) -> str:
    keys = sorted(k for k in set(old) | set(new) if json.dumps(old.get(k), sort_keys=True, default=str)
                  != json.dumps(new.get(k), sort_keys=True, default=str))
    return ", ".join(keys[:6]) + (", ..." if len(keys) > 6 else "") if keys else "unknown"


def save_npz(path, arrays: dict) -> None:
    """``np.savez_compressed`` through the atomic writer (process 0 only)."""
    if jax.process_index() != 0:  # several hosts: one writer (the directory must be shared)
        return
    with atomic_write(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)


def save_text(path, text: str) -> None:
    if jax.process_index() == 0:
        write_text(path, text)


class ChunkStore:
    """The chunks of one study in ``out`` (checked and prepared on construction).

    Raises:
        OptionError: ``out`` holds a study with other settings (its ``study.json`` or a chunk).
    """

    def __init__(self, out, settings: dict, resume: bool):
        self.out = pathlib.Path(out)
        self.dir = self.out / "chunks"
        self.hash = settings_hash(settings)
        manifest = self.out / "study.json"
        old = self._manifest(manifest)
        if old is not None and old.get("hash") != self.hash:
            raise OptionError("out", str(self.out), "holds a different study (settings differ: "
                              f"{_differences(old.get('config') or {}, settings)}); choose another "
                              "output directory")
        self.dir.mkdir(parents=True, exist_ok=True)
        for path in sorted(self.dir.glob("chunk_*.npz")):
            h = self._hash_of(path)
            if h is not None and h != self.hash:
                raise OptionError("out", str(self.out), f"{path.relative_to(self.out)} was computed with "
                                  "other settings (another study); choose another output directory "
                                  f"or delete {self.dir}")
            if not resume and jax.process_index() == 0:
                path.unlink()
        save_text(manifest, json.dumps({"hash": self.hash, "config": settings}, indent=1, default=str))

    @staticmethod
    def _manifest(path):
        try:
            old = json.loads(path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as e:
            warnings.warn(f"{path}: unreadable ({e}); the chunks are checked one by one", StudyWarning,
                          stacklevel=4)
            return None
        return old if isinstance(old, dict) else None

    @staticmethod
    def _hash_of(path):
        """The settings hash stored in a chunk, or None when the file cannot be read."""
        try:
            with np.load(path) as z:
                return str(z[HASH_KEY]) if HASH_KEY in z.files else ""  # "": written without one
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None

    def path(self, c: int) -> pathlib.Path:
        return self.dir / f"chunk_{c:05d}.npz"

    def load(self, c: int) -> dict | None:
        """Chunk c if it is complete and of this study; None if it must be (re)computed."""
        path = self.path(c)
        if not path.exists():
            return None
        try:
            with np.load(path) as z:
                piece = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
            warnings.warn(f"{path} is corrupt ({type(e).__name__}: {e}); recomputing it", StudyWarning,
                          stacklevel=3)
            return None
        h = str(piece.pop(HASH_KEY, ""))
        if h != self.hash:  # checked on construction; a file changed since
            raise OptionError("out", str(self.out), f"{path.name} was computed with other settings")
        return piece

    def save(self, c: int, piece: dict) -> None:
        save_npz(self.path(c), {**piece, HASH_KEY: np.asarray(self.hash)})

    def __repr__(self):
        return f"ChunkStore({os.fspath(self.out)!r})"

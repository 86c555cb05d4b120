"""Writing one exported file: the output checked first, the text made, then written atomically."""

from __future__ import annotations

import pathlib
from collections.abc import Callable


def write_export(path, make_text: Callable[[], str]) -> pathlib.Path:
    """Check ``path``, make the text, write it atomically (an existing file is replaced whole).

    Args:
        path: the file to write.
        make_text: makes the file's text (called after the path is checked, so a bad option
            raises before anything is written).

    Returns:
        The path written.
    """
    from mecanum_jax.internal import check_output, write_text

    check_output(path)
    write_text(path, make_text())
    return pathlib.Path(path)

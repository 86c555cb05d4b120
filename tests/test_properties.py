"""Property-based tests (hypothesis), bounded in time: every input gives a result or one clear error.

(a) Options of the command: the parsers of ``mecanum_jax/cli/_options.py`` and the numeric
    options of ``paper`` through ``main`` (the computation itself is replaced by a sentinel, so
    an example costs milliseconds): success, or one error line, never a traceback or a bug.
(b) Reader inputs: random bytes and mutations (bit flips, truncations, splices) of a small valid
    MCAP file into :func:`mecanum_jax.logs.read_log` give a clean read or a ``LogError``.

Examples are derandomised (the same in every run: CI does not flake) and bounded by
``max_examples`` and ``deadline``; the module takes well under 30 s.
"""

import argparse
import contextlib
import io
import math
import pathlib
import tempfile
from unittest import mock

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mecanum_jax as mj
from mecanum_jax import cli
from mecanum_jax.cli import _options

BOUNDED = settings(max_examples=60, deadline=2000, derandomize=True, database=None,
                   suppress_health_check=[HealthCheck.too_slow])

# numbers as a user may type them: ordinary, extreme, non-finite, and not numbers at all
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-1e3, max_value=1e3).map(lambda x: f"{x:g}"),
    st.integers(min_value=-(10**25), max_value=10**25).map(str),
    st.sampled_from(["0", "-0", "1e-320", "1e308", "1e309", "nan", "-inf", "+inf", "1_000", "0x10", " 2 ", ""]),
    st.text(max_size=12),
)


def _one_line(message) -> bool:
    text = str(message)
    return bool(text.strip()) and "\n" not in text and "Traceback" not in text


# --- (a) option parsers ------------------------------------------------------------------------

@BOUNDED
@given(text=NUMBER_TEXT, positive=st.booleans(), allow_zero=st.booleans())
def test_number_parses_or_refuses_in_one_line(text, positive, allow_zero):
    try:
        x = _options.number(text, "--x", positive=positive, allow_zero=allow_zero)
    except argparse.ArgumentTypeError as e:
        assert _one_line(e) and str(e).startswith("--x: ")
        return
    assert isinstance(x, float) and math.isfinite(x)
    if positive:
        assert x > 0 or (allow_zero and x == 0)


ITEM = st.one_of(
    st.tuples(st.sampled_from(["A", "B", "C", "f", "x", "", "A ", "a"]), st.sampled_from(["=", ":", "", "=="]),
              NUMBER_TEXT).map("".join),
    st.text(max_size=8),
)


@BOUNDED
@given(items=st.lists(ITEM, max_size=5), percent=st.booleans(), sep=st.sampled_from([",", ", ", ";"]))
def test_assignments_parse_or_refuse_in_one_line(items, percent, sep):
    text = sep.join(items)
    try:
        out = _options.assignments(text, ("A", "B", "C", "f"), "--fix", percent=percent)
    except argparse.ArgumentTypeError as e:
        assert _one_line(e) and str(e).startswith("--fix")
        return
    assert set(out) <= {"A", "B", "C", "f"}
    assert all(isinstance(v, float) and math.isfinite(v) for v in out.values())


GEOMETRY_TEXT = st.one_of(
    st.lists(st.tuples(st.sampled_from(["R", "r", "sx", "sy", "k"]), NUMBER_TEXT).map(lambda kv: f"{kv[0]}={kv[1]}"),
             max_size=5).map(",".join),
    st.text(max_size=20),
)


@BOUNDED
@given(text=GEOMETRY_TEXT)
def test_geometry_parses_or_refuses_in_one_line(text):
    try:
        g = _options.geometry(text)
    except argparse.ArgumentTypeError as e:
        assert _one_line(e)
        return
    assert set(g) == set(_options.GEOMETRY) and all(math.isfinite(v) and v > 0 for v in g.values())


class _Reached(BaseException):
    """Raised instead of the computation: every check passed (main catches no BaseException)."""


def _reached(*args, **kwargs):
    raise _Reached()


def _assert_sound(values, out):
    defaults = {"--dt": 1e-3, "--v-ust": 0.5, "--c": 5.0, "--t-r": 2.0, "--t-h": 8.0, "--duration": 10.0}
    x = {**defaults, **{f: float(t) for f, t in values.items()}}
    assert all(math.isfinite(v) for v in x.values()), x
    assert min(x["--dt"], x["--v-ust"], x["--c"]) > 0 and x["--t-h"] > x["--t-r"], x
    assert x["--dt"] <= x["--duration"] <= 1e6 * x["--dt"], x
    assert out in ("fig.png", "fig.pdf"), out


PAPER_FLAGS = ("--dt", "--alpha", "--beta", "--v-ust", "--c", "--t-r", "--t-h", "--duration")


@settings(BOUNDED, max_examples=200)
@given(values=st.fixed_dictionaries({}, optional={f: NUMBER_TEXT for f in PAPER_FLAGS}),
       out=st.sampled_from(["fig.png", "fig.pdf", "fig", "fig.xyz", "", ".", "missing/fig.png"]))
def test_paper_options_run_or_give_one_clear_error(values, out):
    argv = ["paper", "--out", out]
    for flag, text in values.items():
        argv.append(f"{flag}={text}")  # "=" so that a value starting with "-" is a value
    err = io.StringIO()
    with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp), mock.patch.object(
            mj, "section5_check", _reached), contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except _Reached:  # all options and the output passed their checks: are they sound?
            _assert_sound(values, out)
            return
        except SystemExit as e:  # argparse: not a number at all
            assert e.code == 2 and "error: argument" in err.getvalue()
            return
        assert status == 2, err.getvalue()  # a user error, never a bug (1)
        lines = err.getvalue().strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("mecanum-jax paper: error: "), lines
        assert not (pathlib.Path(tmp) / out).is_file() if out and out != "." else True


# --- (b) reader inputs -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def valid_logs(tmp_path_factory):
    """Two small valid logs (2 s of /joint_states at 100 Hz): uncompressed and zstd chunks."""
    from _logs_util import write_joint_log

    from mecanum_jax.logs import read_log

    out = {}
    for compression in ("none", "zstd"):
        path = tmp_path_factory.mktemp("valid") / f"{compression}.mcap"
        write_joint_log(path, n=200, dt=0.01, compression=compression)
        read_log(path)  # the unmutated file reads cleanly
        out[compression] = path.read_bytes()
    return out


def _read(data: bytes, **options):
    from mecanum_jax.logs import LogError, read_log

    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "log.mcap"
        path.write_bytes(data)
        try:
            log = read_log(path, **options)
        except LogError as e:
            assert _one_line(e)
            return None
    assert log.phi.shape[1:] == (4,) and log.phi.shape == log.dphi.shape
    return log


@settings(BOUNDED, max_examples=150)
@given(data=st.one_of(st.binary(max_size=2000),
                      st.binary(max_size=500).map(lambda b: b"\x89MCAP0\r\n" + b)))  # past the magic
def test_random_bytes_read_cleanly_or_raise_log_error(data):
    _read(data)


MUTATION = st.one_of(
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(0, 7)),
                                        min_size=1, max_size=8)),
    st.tuples(st.just("truncate"), st.floats(0, 1, exclude_max=True)),
    st.tuples(st.just("splice"), st.tuples(st.floats(0, 1), st.floats(0, 1), st.binary(max_size=64))),
)


def _mutate(data: bytes, mutation) -> bytes:
    kind, arg = mutation
    b = bytearray(data)
    if kind == "flip":
        for where, bit in arg:
            b[int(where * len(b))] ^= 1 << bit
    elif kind == "truncate":
        b = b[: int(arg * len(b))]
    else:
        lo, hi, junk = arg
        i, j = sorted((int(lo * len(b)), int(hi * len(b))))
        b[i:j] = junk
    return bytes(b)


@settings(BOUNDED, max_examples=300)
@given(compression=st.sampled_from(["none", "zstd"]), mutation=MUTATION, crcs=st.booleans(),
       truncated=st.booleans())
def test_mutated_logs_read_cleanly_or_raise_log_error(valid_logs, compression, mutation, crcs, truncated):
    """With the CRCs checked most mutations stop there; without, they reach the decoders."""
    _read(_mutate(valid_logs[compression], mutation), validate_crcs=crcs, allow_truncated=truncated)

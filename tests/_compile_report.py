"""A pytest plugin that records, per test, its phases' wall times and what JAX compiled.

``pytest --compile-report=PATH`` writes one JSON object a line to ``PATH`` (``PATH.gw0``,
``PATH.gw1``, ... under pytest-xdist, one file per worker): the test's node id, the seconds of
its setup, call and teardown, its outcome, when it ended (Unix time), the CPU seconds of the
process in them (all its threads: a measure that depends less on what else the machine runs),
and the number and seconds of the XLA compilations (JAX's
``/jax/core/compile/backend_compile_duration`` events, persistent-cache hits included, as JAX
counts them) and of the traces (``/jax/core/compile/jaxpr_trace_duration``) that happened
during it, with the persistent-cache hits among them. A module- or session-scoped fixture's
compilations count for the setup of the first test that uses it. Programs compiled in
subprocesses the test starts are not seen. ``benchmarks/suite_times.py`` sums the files per
test file. Without the option the plugin does nothing.
"""

from __future__ import annotations

import json
import os
import time

import pytest

_COMPILE = "/jax/core/compile/backend_compile_duration"
_TRACE = "/jax/core/compile/jaxpr_trace_duration"
_HIT = "/jax/compilation_cache/cache_hits"


class _Recorder:
    def __init__(self, path: str):
        worker = os.environ.get("PYTEST_XDIST_WORKER")
        self.path = f"{path}.{worker}" if worker else path
        self.counts = {"compiles": 0, "compile_s": 0.0, "traces": 0, "trace_s": 0.0, "cache_hits": 0}
        self.row: dict = {}
        open(self.path, "w").close()
        import jax

        jax.monitoring.register_event_duration_secs_listener(self._on_duration)
        jax.monitoring.register_event_listener(self._on_event)

    def _on_duration(self, event: str, duration: float, **kwargs) -> None:
        if event == _COMPILE:
            self.counts["compiles"] += 1
            self.counts["compile_s"] += duration
        elif event == _TRACE:
            self.counts["traces"] += 1
            self.counts["trace_s"] += duration

    def _on_event(self, event: str, **kwargs) -> None:
        if event == _HIT:
            self.counts["cache_hits"] += 1

    def start(self, nodeid: str) -> None:
        for k in self.counts:
            self.counts[k] = type(self.counts[k])(0)
        self.row = {"nodeid": nodeid}

    def phase(self, when: str, seconds: float, cpu_seconds: float) -> None:
        self.row[f"{when}_s"] = round(seconds, 4)
        self.row["cpu_s"] = round(self.row.get("cpu_s", 0.0) + cpu_seconds, 4)

    def outcome(self, report) -> None:
        if report.when == "call" or report.outcome != "passed":  # a failed setup or teardown counts
            self.row.setdefault("outcome", report.outcome)
            if report.outcome != "passed":
                self.row["outcome"] = report.outcome

    def finish(self) -> None:
        self.row["end"] = round(time.time(), 3)
        self.row.update({k: round(v, 4) if isinstance(v, float) else v for k, v in self.counts.items()})
        with open(self.path, "a") as f:
            f.write(json.dumps(self.row) + "\n")


_recorder: _Recorder | None = None


def pytest_addoption(parser):
    parser.addoption("--compile-report", metavar="PATH", default=None,
                     help="write each test's phase times and JAX compilations to PATH (JSON lines)")


def pytest_configure(config):
    global _recorder
    path = config.getoption("--compile-report")
    # under xdist the controller only collects the workers' results; the workers record
    controller = getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput")
    if path and not controller:
        _recorder = _Recorder(path)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    if _recorder is not None:
        _recorder.start(item.nodeid)
    yield
    if _recorder is not None:
        _recorder.finish()


def pytest_runtest_logreport(report):
    if _recorder is not None:
        _recorder.outcome(report)


def _timed(when):
    @pytest.hookimpl(hookwrapper=True)
    def hook(item, *args):
        t, cpu = time.perf_counter(), time.process_time()
        yield
        if _recorder is not None:
            _recorder.phase(when, time.perf_counter() - t, time.process_time() - cpu)

    return hook


pytest_runtest_setup = _timed("setup")
pytest_runtest_call = _timed("call")
pytest_runtest_teardown = _timed("teardown")

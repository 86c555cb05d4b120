"""Test configuration: float64 everywhere (the library never changes JAX's configuration on
import; only the tests do, here), and one persistent compilation cache for the whole run.

Rank promotion is left at JAX's default: the kernels deliberately broadcast per-robot (B,)
parameters against (4, B) wheel arrays in the structure-of-arrays batch layout.

The run's compilation cache is a temporary folder (never the user's cache) made by the first
process of the run and removed by it at the end. It is handed to pytest-xdist's workers and to
every subprocess a test starts through JAX's own environment variables
(``JAX_COMPILATION_CACHE_DIR``, ...), so a program one worker or process compiled is loaded,
not compiled again, by the others. The CLI's cache (``MECANUM_JAX_CACHE``, with its traced
programs) stays off: its own tests set it to their folders. ``MECANUM_TEST_JAX_CACHE=PATH``
keeps the run's cache in PATH (kept afterwards: a second run then compiles almost nothing);
``MECANUM_TEST_JAX_CACHE=off`` turns it off.

Under ``pytest -n N --dist loadgroup`` (``make test``) the tests of a file run in one worker
(its module-scoped fixtures are made once), and so do the files of one family that compile the
same programs (:data:`GROUPS`): a worker that has traced and compiled the fit of a 20 s log
uses it for every such file, where two workers would each trace it.
"""

import os
import shutil
import tempfile

# Cheaper XLA compilation for the test run (and the processes it starts): the suite is
# compilation-bound, and these two flags take about 45% off the CPU seconds of compiling a
# simulate gradient or a rollout on this project's CPU (benchmarks/RESULTS.md, "Test-suite time,
# part 2"): LLVM's optimisation level 0 for the generated code, and XLA's classic loop emitters
# instead of the MLIR fusion emitters. Results change by an ulp or so: the comparisons in the
# tests are within one program or to tolerances above that (one of a round-off-sized quantity,
# in test_montecarlo_reliability.py, has an atol for it). Programs run somewhat slower, which
# the tests' sizes do not feel. The test that scans XLA's optimised HLO (test_batch.py) and the
# cache tests' subprocesses set their own XLA_FLAGS: they compile as a user's process does.
# A flag already in XLA_FLAGS is kept as given; MECANUM_TEST_XLA_FLAGS=off leaves XLA's defaults.
TEST_XLA_FLAGS = {"--xla_backend_optimization_level": "0", "--xla_cpu_use_fusion_emitters": "false"}
if os.environ.get("MECANUM_TEST_XLA_FLAGS", "").strip().lower() not in ("off", "0", "no", "false"):
    _flags = os.environ.get("XLA_FLAGS", "")
    _add = [f"{k}={v}" for k, v in TEST_XLA_FLAGS.items() if k not in _flags]
    os.environ["XLA_FLAGS"] = " ".join([_flags, *_add]).strip()

import jax  # noqa: E402  (after XLA_FLAGS: XLA reads them when the backend starts)
import pytest  # noqa: E402

pytest_plugins = ("_compile_report",)  # --compile-report=PATH: per-test times and compilations

jax.config.update("jax_enable_x64", True)
# tests that call the CLI's main() in this process (and the processes they start) leave the
# CLI's cache off; a test about the cache sets MECANUM_JAX_CACHE itself
os.environ["MECANUM_JAX_CACHE"] = "off"

RUN_CACHE_ENV = "MECANUM_TEST_JAX_CACHE"
# JAX's settings of the run's cache, as environment variables that the processes tests start
# inherit (a test whose subprocess must compile removes them: ``helpers.without_run_cache``)
JAX_CACHE_ENV = {
    "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",  # every program: most are small
    "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0",
}
# Unbounded (JAX's default), so without JAX's eviction: that reads every entry's "-atime" file
# on each write (quadratic in the entries) and warns on every later write once one entry lacks
# it (a process stopped between its two writes). Unbounded, JAX takes no lock: a worker that
# reads an entry another is still writing warns and compiles the program again (rare: the two
# would have to need the same new program at the same moment).
# xdist groups: files (by name prefix) that share compiled programs; any other file is a group
GROUPS = {
    "identification": ("test_identification", "test_validate", "test_design", "test_logs_consistency",
                       "test_honest_bugs", "test_structure", "test_intervals", "test_assumptions",
                       "test_catalogue"),
    "calibration": ("test_calibrate",),
    "montecarlo": ("test_montecarlo",),
}
# Seconds of each file's fast tests (`make test` on this project's 2-core machine; printed by
# ``benchmarks/suite_times.py --weights``): the run hands the xdist groups to the workers
# longest first, so that it does not end on one long group while the other worker idles
# (xdist's own order is by number of tests: test_examples.py's four tests, 20 s, came last).
# A file not listed counts 0.05 s a test. Stale figures only cost balance, never a result.
FILE_SECONDS = {
    "test_batch.py": 37, "test_buckets.py": 29, "test_calibrate.py": 23, "test_simulate.py": 22,
    "test_montecarlo.py": 21, "test_examples.py": 13, "test_calibrate_faults.py": 17,
    "test_identification.py": 17, "test_gradients.py": 16, "test_identification_bad.py": 16,
    "test_design.py": 16, "test_docs.py": 15, "test_controller.py": 12, "test_transforms.py": 11,
    "test_validate.py": 11, "test_montecarlo_reliability.py": 9, "test_calibrate_faults_real.py": 8,
    "test_design_closed_loop.py": 8, "test_identification_cli.py": 7, "test_identification_units.py": 7,
    "test_cli_paper.py": 7, "test_calibrate_cli.py": 5, "test_bad_inputs.py": 4, "test_startup.py": 3,
    "test_logs_cli.py": 3, "test_properties.py": 3, "test_structure.py": 25,
}
_made_here = None  # the folder this process made (and removes at the end)


def _run_cache() -> str | None:
    global _made_here
    value = os.environ.get(RUN_CACHE_ENV, "").strip()
    if value.lower() in ("off", "0", "no", "false", "none"):
        return None
    if not value:  # the first process of the run: xdist's workers inherit the variable
        value = _made_here = tempfile.mkdtemp(prefix="mecanum-jax-test-cache-")
        os.environ[RUN_CACHE_ENV] = value
    os.makedirs(value, exist_ok=True)
    return value


_cache = _run_cache()
if _cache is not None:
    os.environ.update(JAX_CACHE_ENV, JAX_COMPILATION_CACHE_DIR=_cache)
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def pytest_configure(config):
    config.addinivalue_line("markers", "xdist_group(name): tests of one group run in one xdist worker")
    if hasattr(config.option, "loadscopereorder"):  # xdist: keep the order made below
        config.option.loadscopereorder = False


def _group(item) -> str:
    mark = item.get_closest_marker("xdist_group")
    if mark is not None:
        return mark.args[0] if mark.args else mark.kwargs.get("name", "default")
    name = item.path.name
    return next((g for g, prefixes in GROUPS.items() if name.startswith(prefixes)), name)


def pytest_collection_modifyitems(config, items):
    """Mark each test with its xdist group; order the groups longest first (``FILE_SECONDS``),
    each group's tests in their file's order."""
    weight: dict[str, float] = {}  # seconds of each group
    group_of: dict[str, str] = {}
    counted: set = set()  # (group, file) pairs whose FILE_SECONDS are in weight
    for item in items:
        group = group_of[item.nodeid] = _group(item)
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(group))
        name = item.path.name
        if name not in FILE_SECONDS:
            weight[group] = weight.get(group, 0.0) + 0.05
        elif (group, name) not in counted:
            counted.add((group, name))
            weight[group] = weight.get(group, 0.0) + FILE_SECONDS[name]
    items.sort(key=lambda item: -weight[group_of[item.nodeid]])  # stable: a file keeps its order


def pytest_unconfigure(config):
    if _made_here is not None and not hasattr(config, "workerinput"):
        shutil.rmtree(_made_here, ignore_errors=True)


@pytest.fixture
def key():
    return jax.random.key(0)


@pytest.fixture
def paper_params():
    import mecanum_jax as mj

    return mj.ModelParams.paper()

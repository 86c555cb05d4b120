"""Start-up: ``--help``, every ``COMMAND --help`` and ``log-info`` import no
JAX, and the lazy ``import mecanum_jax`` keeps every public name, ``dir()`` and static typing.

The timings are a benchmark (``benchmarks/startup.py``, results in ``benchmarks/RESULTS.md``),
not a test; here each check runs in a fresh interpreter and looks at ``sys.modules``.
"""

from __future__ import annotations

import ast
import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
LOG = ROOT / "data" / "multisine_paper_noisy.mcap"
COMMANDS = ("paper", "simulate", "log-info", "identify", "montecarlo", "calibrate")
HEAVY = ("jax", "jaxlib", "optax", "matplotlib")

# the public names of `import mecanum_jax` when it imported everything eagerly (c8caf03)
EAGER_NAMES = sorted("""
    Chirp DataError MecanumError ModelParams Multisine NULL_TORQUE OptionError OutputError PathSpec
    PhysicalParams State THETA_NAMES Trajectory body_acceleration body_to_world chirp eigenvalues
    effective_inertia effective_mass forward_dynamics forward_kinematics friction_torque
    inverse_dynamics inverse_kinematics jacobian jacobian_pinv kinetic_energy mass_matrix
    mass_matrix_inv multisine normal_force path_wheel_kinematics platform_dynamics platform_mass
    power regressor section5_check section5_path sgn simulate simulate_platform speed_profile step
    theta_of vector_field world_to_body
""".split() + "MODELS Model PaperModel RollingModel model_of".split()  # plus the models (added since)
               + "ArrayLike Body Matrix4 Scalar Smoothing Torque Wheels".split())  # and the type aliases


def _python(code: str, home: pathlib.Path) -> str:
    """The last line ``code`` prints, run in a fresh interpreter with a bare environment
    (``home`` as HOME: the default cache folder is under it)."""
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       env={"PATH": "", "MECANUM_JAX_CACHE": "", "HOME": str(home)})
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout.strip().splitlines()[-1]


def test_help_commands_and_log_info_import_no_jax(tmp_path):
    """Each command line in turn, in one fresh process: after each, no JAX (nor optax,
    matplotlib) was imported; --help needs no NumPy either. The cache is on by default here
    (MECANUM_JAX_CACHE unset), so turning it on would import JAX: it must not happen."""
    lines = [["--help"], *([c, "--help"] for c in COMMANDS), ["log-info", str(LOG)]]
    code = f"""
import contextlib, io, json, sys
from mecanum_jax.cli import main
out = []
for argv in {lines!r}:
    with contextlib.redirect_stdout(io.StringIO()) as text:
        try:
            rc = main(argv)
        except SystemExit as e:
            rc = e.code
    out.append([argv, rc, [m for m in {HEAVY!r} + ("numpy", "numpy.ma", "mcap") if m in sys.modules],
                text.getvalue()])
print(json.dumps(out))
"""
    runs = json.loads(_python(code, tmp_path))
    assert not (tmp_path / ".cache").exists()  # the compilation cache was not turned on
    for argv, rc, loaded, text in runs:
        assert rc == 0, (argv, text)
        heavy = [m for m in loaded if m != "numpy"]  # numpy.ma, mcap: 15% of log-info's start
        assert not heavy, f"mecanum-jax {' '.join(argv)} imported {heavy}"
        if argv[-1] == "--help":
            assert "numpy" not in loaded, f"mecanum-jax {' '.join(argv)} imported numpy"
            assert "usage: mecanum-jax" in text
    assert "identify:" in runs[-1][3]  # log-info did read the log


def test_log_info_loads_no_module_it_does_not_use(tmp_path):
    """What log-info does not need stays unloaded: JSON (a CDR log), glob (a file, not a bag
    directory), hashlib and OpenSSL (it shows no digest), threads (a small file). Each was
    0.5-3 ms of its ~140 ms (benchmarks/RESULTS.md)."""
    code = f"""
import contextlib, io, sys
from mecanum_jax.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    rc = main(["log-info", {str(LOG)!r}])
print(rc, [m for m in ("json", "glob", "hashlib", "_hashlib", "threading", "concurrent.futures")
           if m in sys.modules])
"""
    assert _python(code, tmp_path) == "0 []"


def _program(argv: list[str], home: pathlib.Path) -> subprocess.CompletedProcess:
    """``mecanum-jax argv`` through :func:`mecanum_jax.cli.console` (what the console script
    runs), an exit hook reporting on stderr whether the interpreter's teardown ran and the
    state of the garbage collector then; stdout to a file (block-buffered, as in a pipe)."""
    code = f"""
import atexit, gc, sys
atexit.register(lambda: print("teardown; collector on:", gc.isenabled(), file=sys.stderr))
sys.argv = ["mecanum-jax", *{argv!r}]
from mecanum_jax.cli import console
console()
"""
    out = home / "stdout.txt"
    with open(out, "w") as f:
        r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, stdout=f, stderr=subprocess.PIPE,
                           text=True, env={"PATH": "", "MECANUM_JAX_CACHE": "off", "HOME": str(home)})
    r.stdout = out.read_text()
    return r


def test_the_program_ends_log_info_without_teardown_and_loses_no_output(tmp_path):
    """``log-info`` ends with ``os._exit`` after flushing: its whole summary reaches a file,
    its exit status is kept (0 read, 2 unreadable, with the one-line error), and no exit hook
    runs (the teardown is skipped)."""
    ok = _program(["log-info", str(LOG)], tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith("log:") and ok.stdout.rstrip().splitlines()[-1].startswith("simulate:")
    assert "teardown" not in ok.stderr
    bad = _program(["log-info", str(tmp_path / "missing.mcap")], tmp_path)
    assert bad.returncode == 2
    assert bad.stderr.splitlines() == [f"mecanum-jax log-info: error: {tmp_path / 'missing.mcap'}: "
                                       "no such file or directory"]


def test_the_program_turns_the_collector_back_on_for_a_command_that_computes(tmp_path):
    """The garbage collector, off while the program starts, is on again for a command that
    computes (here one refused after JAX and the cache came up), which exits the usual way."""
    r = _program(["paper", "--dt", "0"], tmp_path)
    assert r.returncode == 2
    assert r.stderr.splitlines()[-1] == "teardown; collector on: True", r.stderr


def test_the_logs_package_reads_a_log_without_jax(tmp_path):
    """``mecanum_jax.logs`` (what log-info uses) imports and reads with NumPy alone."""
    code = f"""
import sys
from mecanum_jax.logs import ReadOptions, inspect_log, read_log
lg = read_log({str(LOG)!r})
info = inspect_log({str(LOG)!r})
print(lg.phi.shape[1], info.readable, [m for m in {HEAVY!r} + ("pathlib",) if m in sys.modules])
"""
    # nor pathlib (with urllib.parse, 4% of log-info's start-up): the reader uses os.path
    assert _python(code, tmp_path) == "4 True []"


def test_import_mecanum_jax_imports_no_jax_and_keeps_the_config(tmp_path):
    code = """
import sys
import mecanum_jax as mj
before = 'jax' in sys.modules
p = mj.ModelParams.paper()  # first use of a name imports its module (and JAX)
import jax
print(before, 'jax' in sys.modules, jax.config.jax_enable_x64, jax.config.jax_compilation_cache_dir)
"""
    assert _python(code, tmp_path) == "False True False None"


def test_public_names_and_dir_are_those_of_the_eager_import(tmp_path):
    code = """
import json, mecanum_jax as mj
names = sorted(n for n in dir(mj) if not n.startswith('_'))
star = {}
exec('from mecanum_jax import *', star)
print(json.dumps([names, sorted(mj.__all__), sorted(n for n in star if not n.startswith('_')),
                  mj.__version__]))
"""
    names, all_, star, version = json.loads(_python(code, tmp_path))
    assert names == EAGER_NAMES
    assert all_ == EAGER_NAMES
    assert star == EAGER_NAMES
    assert version == "0.1.0"


def test_each_lazy_name_is_the_object_its_module_defines():
    import importlib

    import mecanum_jax
    import mecanum_jax.internal
    import mecanum_jax.logs

    for pkg in (mecanum_jax, mecanum_jax.internal, mecanum_jax.logs):
        base = pkg.__name__ if pkg.__name__ != "mecanum_jax.internal" else "mecanum_jax"
        for name, where in pkg._LAZY.items():
            module, _, attr = where.partition(":")
            assert getattr(pkg, name) is getattr(importlib.import_module(f"{base}.{module}"), attr or name)
        assert set(pkg.__all__) <= set(dir(pkg))
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        mecanum_jax.no_such_name  # noqa: B018
    assert not hasattr(mecanum_jax.logs, "simulate")


@pytest.mark.parametrize("path", ["mecanum_jax/__init__.py", "mecanum_jax/internal.py",
                                  "mecanum_jax/logs/__init__.py"])
def test_type_checkers_see_the_same_names_as_the_lazy_map(path):
    """The ``if TYPE_CHECKING:`` imports (what mypy, pyright and editors read) name exactly the
    lazy map's names, each from the module the map says, and ``__all__`` lists them."""
    tree = ast.parse((ROOT / path).read_text())
    static: dict[str, str] = {}
    lazy: dict[str, str] = {}
    all_: list[str] | None = None
    for node in tree.body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.level == 1, ast.unparse(imp)
                for a in imp.names:
                    assert a.asname, f"{ast.unparse(imp)}: re-export as 'X as X' for type checkers"
                    static[a.asname] = imp.module + ("" if a.name == a.asname else f":{a.name}")
        elif isinstance(node, ast.Assign) and ast.unparse(node.targets[0]) == "_LAZY":
            lazy = ast.literal_eval(node.value)
        elif isinstance(node, ast.Assign) and ast.unparse(node.targets[0]) == "__all__":
            all_ = ast.literal_eval(node.value)
    assert static and static == lazy
    errors = {"DataError", "MecanumError", "OptionError", "OutputError"}  # the package's eager names
    eager = errors if path == "mecanum_jax/__init__.py" else set()
    assert all_ is not None and sorted(all_) == sorted({*lazy, *eager})


def test_the_cache_is_turned_on_for_a_command_that_computes(tmp_path):
    """The cache still comes on (after parsing) for a command that uses JAX."""
    code = f"""
import contextlib, io, os
os.environ["MECANUM_JAX_CACHE"] = {str(tmp_path / "c")!r}
from mecanum_jax.cli import main
with contextlib.redirect_stderr(io.StringIO()):
    rc = main(["paper", "--dt", "0"])  # refused by the command, after the cache is on
import jax
print(rc, jax.config.jax_compilation_cache_dir)
"""
    assert _python(code, tmp_path) == f"2 {tmp_path / 'c'}"


def test_the_readers_unique_median_and_percentile_are_numpys():
    """``logs/_nd.py`` (NumPy's functions without their numpy.ma import) gives NumPy's values."""
    import numpy as np

    from mecanum_jax.logs._nd import median, percentile, unique

    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 10, 57, 1000):
        for _ in range(20):
            a = rng.normal(size=n) * rng.exponential()
            a = np.round(a) if rng.random() < 0.3 else a
            assert median(a) == float(np.median(a))
            for q in (0, 5, 37.3, 50, 95, 99.9, 100):
                assert percentile(a, q) == float(np.percentile(a, q)), (n, q)
            b = rng.integers(0, 5, size=n)
            assert unique(b) == np.unique(b).tolist()
    assert np.isnan(median(np.array([1.0, np.nan]))) and np.isnan(percentile(np.array([np.nan]), 95))
    assert unique(np.zeros(0, np.int64)) == [] and np.isnan(median(np.zeros(0)))

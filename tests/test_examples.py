"""The README's quick start and the examples run as written.

The quick start runs in a fresh interpreter, as a user pastes it (JAX's defaults: float32).
The examples run as scripts in the test's process (``runpy``, ``__name__ == "__main__"``, their
own ``sys.argv``): each sets the float64 the tests run in itself, and a process of their own
would only add an interpreter, JAX and matplotlib to start (~1.6 s each here).
"""

import pathlib
import re
import runpy
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def run(args, **kw):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, check=True, cwd=ROOT, **kw).stdout


def run_example(capsys, script, *argv):
    """stdout of ``python examples/SCRIPT ARGV...``, run in this process."""
    capsys.readouterr()
    saved = sys.argv
    sys.argv = [str(ROOT / "examples" / script), *map(str, argv)]
    try:
        runpy.run_path(sys.argv[0], run_name="__main__")
    finally:
        sys.argv = saved
    return capsys.readouterr().out


def test_readme_quick_start():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Install and quick start.*?```python\n(.*?)```", text, re.S).group(1)
    out = run(["-c", block])
    assert "(1000, 21)" in out


def _target_error(out: str) -> float:
    return float(re.search(r"error ([0-9.e-]+)", out).group(1))


def test_optimal_torques_moves_towards_target(capsys):
    """Fast twin of the slow test below: 50 Adam steps through ``simulate`` (the same program)
    bring the final pose from |target| = 0.62 to about 0.24 of it."""
    out = run_example(capsys, "optimal_torques.py", "--steps", "50")
    assert _target_error(out) < 0.4, out


@pytest.mark.slow  # 200 Adam steps: ~15 s here (the fast twin above runs 50)
def test_optimal_torques_reaches_target(capsys):
    out = run_example(capsys, "optimal_torques.py")
    assert _target_error(out) < 0.02, out  # 2 cm / rad of the target after 200 Adam steps


def test_linearisation_predicts_perturbation(capsys):
    out = run_example(capsys, "linearise.py")
    assert float(re.search(r"prediction error: ([0-9.e-]+)", out).group(1)) < 1e-10


def test_compare_models_figure(tmp_path, capsys):
    out = run_example(capsys, "compare_models.py", tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    assert float(re.search(r"differ by up to ([0-9.]+) m", out).group(1)) > 0.5

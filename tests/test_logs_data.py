"""The shipped sample logs in data/: readable, and they hold what data/generate.py says."""

import math
import pathlib

import numpy as np
import pytest

from mecanum_jax.logs import read_log

DATA = pathlib.Path(__file__).parents[1] / "data"
E4 = np.array([1.0, 1.0, -1.0, -1.0])  # the fourth wheel mode (PAPER_NOTES)


def _load(name):
    return read_log(DATA / name)


def test_sizes_small():
    files = sorted(DATA.glob("*.mcap"))
    assert len(files) == 4
    assert sum(f.stat().st_size for f in files) < 8e6


@pytest.mark.parametrize("name", ["multisine_paper.mcap", "multisine_paper_noisy.mcap",
                                  "section5_paper.mcap", "turn_rolling.mcap"])
def test_common_content(name):
    lg = _load(name)
    assert lg.duration == pytest.approx(20.0, abs=0.01)
    assert lg.dt == pytest.approx(0.005, rel=1e-5)
    assert lg.hold == "zoh" and lg.geometry == {"R": 0.035, "r": 0.015, "sx": 0.095,
                                                "sy": 0.158}
    assert (lg.truth["A"], lg.truth["C"], lg.truth["f"]) == (0.0011250000000000003, 5e-4, 0.002)
    assert lg.truth["smoothing"] == "paper" and lg.truth["integrator"] == "rk4"


def test_multisine_excites_fourth_mode():
    lg = _load("multisine_paper.mcap")
    assert lg.truth["model"] == "paper" and lg.truth["excitation"] == "multisine"
    assert np.std(lg.dphi @ E4) > 0.3 * np.std(lg.dphi @ np.ones(4))


def test_noisy_is_the_same_run_with_noise():
    clean, noisy = _load("multisine_paper.mcap"), _load("multisine_paper_noisy.mcap")
    assert len(noisy.t) == len(clean.t)
    err = noisy.tau - clean.tau
    assert 0.01 < np.std(err) / np.std(clean.tau) < 0.04  # "2% effort noise"
    assert np.max(np.abs(noisy.phi - clean.phi)) < 2 * 2 * math.pi / 4096 + 0.05


def test_section5_path():
    lg = _load("section5_paper.mcap")
    o = lg.odom
    np.testing.assert_allclose(o["yaw"], -math.pi / 4, atol=1e-3)
    d = np.hypot(o["x"][-1], o["y"][-1])
    assert d > 2.0
    assert math.atan2(o["y"][-1], o["x"][-1]) == pytest.approx(math.pi / 6, abs=1e-3)


def test_turn_log_translates_and_turns():
    lg = _load("turn_rolling.mcap")
    assert lg.truth["model"] == "rolling"
    o = lg.odom
    both = (np.hypot(o["vx"], o["vy"]) > 0.05) & (np.abs(o["w"]) > 0.2)
    assert both.mean() > 0.3
    assert np.max(np.abs(lg.dphi @ E4)) < 1e-9  # rolling: wheels follow the platform


@pytest.mark.slow
def test_generator_reproduces_shipped_files(tmp_path):
    """`make data` gives back the shipped files byte for byte (in a process compiled as a user's
    is: the test run's cheaper XLA flags move results by an ulp, and so the compressed bytes)."""
    import os
    import subprocess
    import sys

    from helpers import user_xla_env

    subprocess.run([sys.executable, str(DATA / "generate.py"), str(tmp_path)], check=True,
                   env=user_xla_env(dict(os.environ)), capture_output=True)
    names = sorted(p.name for p in DATA.glob("*.mcap"))
    assert sorted(p.name for p in tmp_path.glob("*.mcap")) == names
    for name in names:
        assert (tmp_path / name).read_bytes() == (DATA / name).read_bytes(), name

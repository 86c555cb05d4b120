"""``mecanum-jax identify`` end to end on MCAP files: shipped samples, generated logs, bad input."""

import json
import pathlib

import pytest
from _logs_util import write_joint_log
from test_logs_bad import CASES

from mecanum_jax import cli
from mecanum_jax.logs import simulate_log

DATA = pathlib.Path(__file__).resolve().parents[1] / "data"
KT_RTOL = 0.01  # torque constant with the mass known
NOISY_RTOL = 0.02  # realistic sensor noise


def test_identify_sample_log(tmp_path, capsys):
    out, fig = tmp_path / "fit.json", tmp_path / "fit.png"
    rc = cli.main(["identify", str(DATA / "multisine_paper_noisy.mcap"), "--json", str(out),
                   "--plot", str(fig)])
    text = capsys.readouterr().out
    assert rc == 0
    assert text.startswith("model: paper (the log's metadata says")
    assert "95% interval" in text and "truth" in text and "verdict: identified: A" in text
    d = json.loads(out.read_text())
    truth = d["fit"]["truth"]
    for k in ("A", "B", "C", "f"):
        e = d["params"][k]
        assert e["identified"] and abs(e["value"] - truth[k]) < 0.02 * truth[k]
    assert fig.stat().st_size > 10_000


def test_identify_current_log_with_mass(tmp_path, capsys):
    """An MCAP written by the logs module with effort as motor current: --effort current
    --mass metadata recovers the torque constant."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import mecanum_jax as mj
    from mecanum_jax.logs import Sensor

    kt = 0.08
    path = tmp_path / "current.mcap"
    p = mj.ModelParams.paper()
    simulate_log(path, excitation="multisine", duration=20.0, model="rolling", params=p, kt=kt,
                 sensor=Sensor.realistic(), seed=3)
    out = tmp_path / "fit.json"
    rc = cli.main(["identify", str(path), "--effort", "current", "--mass", "metadata",
                   "--json", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    d = json.loads(out.read_text())
    assert d["model"] == "rolling" and d["params"]["A"].get("fixed")
    assert abs(d["params"]["kt"]["value"] - kt) < KT_RTOL * kt, d["params"]["kt"]
    # the known mass makes the rest absolute again (also test_identification.py's slow
    # test_current_with_mass_known, on the API)
    nf, truth = d["combinations"]["Nf"]["value"], d["fit"]["truth"]["Nf"]
    assert abs(nf - truth) < NOISY_RTOL * truth, (nf, truth)
    # the Monte Carlo issue samples from this file (`montecarlo --from-fit`)
    from mecanum_jax.montecarlo._study import FitSampler

    s = FitSampler.from_json(str(out))
    assert set(s.names) == {"B", "C", "f"}  # A fixed by the mass; kt is not a model parameter


@pytest.mark.parametrize("case", [c for c in CASES if c != "wrong array length"])
def test_bad_logs_reach_the_user(tmp_path, case, capsys):
    make, match = CASES[case]
    f = tmp_path / "bad.mcap"
    make(f)
    rc = cli.main(["identify", str(f)])
    out, err = capsys.readouterr()
    assert rc == 2 and "Traceback" not in out + err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mecanum-jax identify: error: ")
    assert str(f) in lines[0]
    if match:
        assert match in lines[0]


def test_missing_geometry_and_missing_file(tmp_path, capsys):
    f = tmp_path / "nogeo.mcap"
    write_joint_log(f, n=600)  # no robot metadata
    assert cli.main(["identify", str(f)]) == 2
    err = capsys.readouterr().err
    assert "geometry unknown" in err and "--geometry" in err
    assert cli.main(["identify", str(tmp_path / "absent.mcap")]) == 2
    assert "absent.mcap" in capsys.readouterr().err


@pytest.mark.parametrize("argv, match", [
    (["--geometry", "R=0.035"], "--geometry needs R, r, sx and sy"),
    (["--fix", "Q=1"], "expected NAME=VALUE"),
    (["--mass", "heavy"], "--mass must be a number"),
])
def test_bad_flags(argv, match, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["identify", str(DATA / "turn_rolling.mcap"), *argv])
    assert e.value.code == 2
    assert match in capsys.readouterr().err


def test_split_gapped_log(tmp_path, capsys):
    import numpy as np
    from _logs_util import START

    n = 800
    ns = START + np.arange(n) * 5_000_000
    ns[400:] += 500_000_000  # a 0.5 s gap: two 2 s segments
    f = tmp_path / "gap.mcap"
    write_joint_log(f, n=n, stamp_ns=ns)
    assert cli.main(["identify", str(f)]) == 2
    assert "segments" in capsys.readouterr().err
    # with --split the segments reach the fit (which then asks for the geometry)
    assert cli.main(["identify", str(f), "--split"]) == 2
    assert "geometry unknown" in capsys.readouterr().err

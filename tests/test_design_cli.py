"""``mecanum-jax excite``: the plan MCAP (read back by the project's reader with CRCs checked and
by mcap-ros2's decoder), the CSV, JSON and figure, and bad input in one line.

The design's structure matches ``test_design.SMALL``, so in one pytest process the compiled
program is shared.
"""

import contextlib
import io
import json

import numpy as np
import pytest

import mecanum_jax as mj
from mecanum_jax.cli import main

SMALL = ["--duration", "4", "--steps", "3", "--starts", "2", "--baseline", "3", "--harmonics", "4",
         "--model", "paper"]


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("excite")
    files = {k: d / f"plan.{k}" for k in ("mcap", "csv", "json", "png")}
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["excite", *SMALL, "--out", str(files["mcap"]), "--csv", str(files["csv"]),
                   "--json", str(files["json"]), "--plot", str(files["png"]), "--rate", "25"])
    assert rc == 0
    return files, buf.getvalue()


def test_prints_targets_intervals_baseline_and_limits(outputs):
    _, text = outputs
    for word in ("targets: 2A+C, 4B+C, Nf", "printed model", "baseline", "limits (used / allowed",
                 "torque", "wheel_speed", "room", "ros2 bag play"):
        assert word in text, word


def test_plan_mcap_reads_back_with_both_readers(outputs):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from mecanum_jax.logs import read_log

    files, _ = outputs
    plan = json.loads(files["json"].read_text())
    with open(files["mcap"], "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        topics = {c.topic for c in r.get_summary().channels.values()}
        md = {m.name: m.metadata for m in r.iter_metadata()}
        cmds = [(msg.log_time, m) for _, _, msg, m in r.iter_decoded_messages(topics=["/cmd_vel"])]
    assert topics == {"/cmd_vel", "/plan/joint_states"}  # never /joint_states
    assert len(cmds) == 4 * 25 + 2  # 25 Hz over 4 s, both ends, then the zero twist
    t = np.array([c[0] for c in cmds]) * 1e-9
    np.testing.assert_allclose(np.diff(t), 1 / 25, atol=1e-6)
    for _, m in cmds:
        assert m.header.stamp.sec == 0 and m.header.stamp.nanosec == 0
        assert m.header.frame_id == "base_link"
    last = cmds[-1][1].twist
    assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0)
    assert max(abs(m.twist.linear.x) for _, m in cmds) > 0.01
    assert json.loads(md["plan"]["targets"]) == ["2A+C", "4B+C", "Nf"]
    assert set(json.loads(md["plan"]["predicted"])) == {"2A+C", "4B+C", "Nf"}
    assert "torque" in json.loads(md["plan"]["limits"])
    assert json.loads(md["plan"]["predicted"]) == plan["predicted"]
    # the project's reader (CRCs checked) reads the expected motion
    log = read_log(files["mcap"], topic="/plan/joint_states")
    rows = np.loadtxt(files["csv"], delimiter=",", skiprows=1)
    assert log.dphi.shape == (len(rows), 4)
    assert np.abs(log.tau).max() <= plan["limits"]["torque"]["allowed"] + 1e-9
    assert log.geometry["R"] == pytest.approx(0.035)


def test_csv_and_figure(outputs):
    files, _ = outputs
    head = files["csv"].read_text().splitlines()[0]
    assert head == "t,x,y,yaw,vx,vy,wz"
    rows = np.loadtxt(files["csv"], delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[-1, 1:4], rows[0, 1:4], atol=1e-9)  # back at the start
    assert files["png"].read_bytes()[:4] == b"\x89PNG"


def test_plain_twist_option(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from mecanum_jax.logs import write_plan

    t = np.linspace(0, 2, 401)
    v = np.stack([0.2 * np.sin(np.pi * t / 2) ** 2, 0 * t, 0.5 * np.sin(np.pi * t)], 1)
    write_plan(tmp_path / "p.mcap", t, v, cmd_type="twist")
    with open(tmp_path / "p.mcap", "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = [(s.name, m) for s, _, _, m in r.iter_decoded_messages()]
    assert {s for s, _ in msgs} == {"geometry_msgs/msg/Twist"}
    assert len(msgs) == 2 * 50 + 2
    np.testing.assert_allclose(msgs[50][1].linear.x, 0.2, rtol=1e-9)


@pytest.mark.parametrize("extra,word", [
    (["--torque", "0.02"], "torque limit"),
    (["--room", "0.2x0.2"], "room"),
    (["--start", "5,1,0"], "start"),
    (["--speed", "nan"], "--speed"),
    (["--speed", "-1"], "--speed"),
    (["--room", "3"], "--room"),
    (["--duration", "1"], "duration"),
    (["--torque-margin", "1.5"], "--torque-margin"),
    (["--params", "robot.toml", "--from-fit", "fit.json"], "give one of them"),
    (["--from-fit", "/nonexistent/fit.json"], "no such file"),
])
def test_bad_input_is_one_line(extra, word, capsys, tmp_path):
    with pytest.raises(SystemExit) if extra[0] in ("--speed", "--room") and word.startswith("--") \
            else _nothing():
        rc = main(["excite", *SMALL, "--out", str(tmp_path / "x.mcap"), *extra])
        assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [x for x in err if "error" in x]  # argparse prints its usage above the error line
    assert len(errors) == 1 and word in errors[0] and errors[0] == err[-1], err
    assert not (tmp_path / "x.mcap").exists()


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False


# a robot 10% off the paper's (A, C up; B, f down): the nominal a fit or a parameter file gives
OFF = {"A": 1.1, "B": 0.9, "C": 1.1, "f": 0.9}


def _excite(args):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["excite", *SMALL, *args])
    return rc, buf.getvalue()


def _off_values():
    p = mj.ModelParams.paper()
    return {k: float(getattr(p, k)) * s for k, s in OFF.items()}, p


def _designed_for(plan, values):
    """The plan was designed for ``values``: its nominal, and its targets' nominal values."""
    for k, v in values.items():
        assert plan["nominal"][k] == pytest.approx(v, rel=1e-12), k
    pred = plan["predicted"]
    assert pred["2A+C"]["value"] == pytest.approx(2 * values["A"] + values["C"], rel=1e-12)
    assert pred["4B+C"]["value"] == pytest.approx(4 * values["B"] + values["C"], rel=1e-12)
    lo, hi = pred["2A+C"]["interval95"]
    assert lo < pred["2A+C"]["value"] < hi


def test_from_fit_designs_for_the_fitted_robot(tmp_path):
    """``--from-fit FIT.json``: an ``identify --json`` result (its layout: kind, model, geometry,
    params with value/std/ci95/identified) gives the nominal robot."""
    values, p = _off_values()
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({
        "kind": "fit", "model": "paper",
        "geometry": {k: float(getattr(p, k)) for k in ("R", "r", "sx", "sy")},
        "params": {k: {"value": v, "std": 0.01 * v, "ci95": [0.98 * v, 1.02 * v],
                       "identified": True} for k, v in values.items()}}))
    out = tmp_path / "plan.json"
    rc, text = _excite(["--from-fit", str(fit), "--json", str(out)])
    assert rc == 0 and f"wrote {out}" in text
    plan = json.loads(out.read_text())
    _designed_for(plan, values)
    assert plan["nominal"]["R"] == pytest.approx(float(p.R))


def test_params_file_as_simulate_takes_it(tmp_path):
    """``--params FILE``: the TOML ``simulate --params`` reads (a [params] table; what it lacks
    takes the paper's values)."""
    values, _ = _off_values()
    toml = tmp_path / "robot.toml"
    toml.write_text("[params]\n" + "".join(f"{k} = {v!r}\n" for k, v in values.items()))
    out = tmp_path / "plan.json"
    rc, _ = _excite(["--params", str(toml), "--json", str(out)])
    assert rc == 0
    _designed_for(json.loads(out.read_text()), values)

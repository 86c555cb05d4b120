"""``mecanum-jax identify LOG... --validate HELD_OUT...`` end to end on MCAP files."""

import dataclasses
import json

import pytest

from mecanum_jax import cli

DURATION, RATE = 10.0, 125.0  # test_validate.py's logs: in one process the fit and the
# validation of the training and held-out logs below run the programs that file compiled


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Training and held-out MCAP logs of one robot (realistic sensors; the robot, model and
    shapes of test_validate.py's ``off_fit``), and a log of another robot (another wheel radius)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import mecanum_jax as mj
    from mecanum_jax.logs import Sensor, simulate_log

    d = tmp_path_factory.mktemp("validate")
    p = mj.ModelParams.paper()
    q = dataclasses.replace(p, A=p.A * 1.25, B=p.B * 0.8, C=p.C * 1.1, f=p.f * 0.88)  # test_validate._off
    out = {}
    for name, params, seed in (("train", q, 0), ("held", q, 1), ("other", dataclasses.replace(q, R=p.R * 1.2), 2)):
        path = d / f"{name}.mcap"
        simulate_log(path, excitation="multisine", duration=DURATION, rate=RATE, model="paper",
                     params=params, sensor=Sensor.realistic(), seed=seed)
        out[name] = path
    out["dir"] = d
    return out


def test_identify_validate(logs, capsys):
    out = logs["dir"] / "fit.json"  # (the figure: tests/test_validate.py::test_json_and_figure)
    rc = cli.main(["identify", str(logs["train"]), "--validate", str(logs["held"]), "--json",
                   str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "validation on 1 held-out log(s): " in text and str(logs["held"]) in text
    assert "nominal RMS" in text and "identified RMS" in text and "free run" in text
    d = json.loads(out.read_text())
    v = d["validation"]
    assert [h["horizon_s"] for h in v["horizons"]] == [1.0, 5.0, None]
    five = v["horizons"][1]
    assert five["identified"]["dphi"]["rms"] <= 0.5 * five["baseline"]["dphi"]["rms"]
    assert v["logs"][0]["log"] == str(logs["held"])


def test_identify_validate_from_fit(logs, capsys):
    """An earlier fit as the baseline: the same parameters predict the same."""
    out = logs["dir"] / "fit.json"
    if not out.exists():
        assert cli.main(["identify", str(logs["train"]), "--json", str(out), "--no-progress"]) == 0
        capsys.readouterr()
    rc = cli.main(["identify", str(logs["train"]), "--validate", str(logs["held"]), "--from-fit",
                   str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0 and f"baseline: --from-fit {out}" in text
    rows = [ln.split() for ln in text.splitlines() if "wheel rates [rad/s]" in ln]
    assert len(rows) == 3
    for r in rows:  # baseline RMS and identified RMS agree (the same fit, refitted)
        b, i = float(r[-6]), float(r[-4])
        assert abs(b - i) <= 0.01 * i, r


@pytest.mark.parametrize("which, match", [
    ("train", "holds the same data as the training log"),
    ("other", "geometry R="),
])
def test_bad_held_out_is_refused_in_one_line(logs, capsys, which, match):
    rc = cli.main(["identify", str(logs["train"]), "--validate", str(logs[which]), "--no-progress"])
    out, err = capsys.readouterr()
    assert rc == 2 and "Traceback" not in out + err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mecanum-jax identify: error: "), err
    assert match in lines[0]


@pytest.mark.parametrize("extra, match", [
    (["--from-fit", "x.json"], "is the baseline of --validate"),
    (["--validate", "HELD", "--per-log"], "with --per-log"),
    (["--validate", "HELD", "--json", "HELD"], "--json"),
])
def test_bad_options(logs, capsys, extra, match):
    extra = [str(logs["held"]) if a == "HELD" else a for a in extra]
    rc = cli.main(["identify", str(logs["train"]), *extra, "--no-progress"])
    out, err = capsys.readouterr()
    assert rc == 2 and "Traceback" not in out + err
    assert len(err.strip().splitlines()) == 1 and match in err, err

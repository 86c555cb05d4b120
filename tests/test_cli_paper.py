import re

import pytest
from helpers import failing_run

import mecanum_jax as mj
from mecanum_jax.cli import _paper, main


def test_paper_check_cli(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert main(["paper", "--duration", "3", "--t-r", "1", "--t-h", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    rows = [line for line in text.splitlines() if "set state at t=0" in line]
    assert len(rows) == 2  # wheel space and platform form
    for row in rows:
        errs = [float(x) for x in re.findall(r"\d\.\d+e[-+]\d+", row)]
        assert len(errs) == 6 and max(errs[:3]) < 1e-10 and max(errs[3:]) < 1e-9, row
    assert out.stat().st_size > 50_000


@pytest.mark.parametrize(("argv", "start"), [
    (["paper", "--dt", "-1"], "--dt = -1.0: must be finite and > 0"),
    (["paper", "--dt", "5", "--duration", "1"], "--duration = 1.0: must be between --dt (5 s)"),
])
def test_paper_cli_bad_input_is_one_line(argv, start, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mecanum-jax paper: error: " + start), err


# the top level of the command (mecanum_jax/cli/__init__.py); its bugs: tests/test_bad_inputs.py

@pytest.mark.parametrize(("exc", "text"), [
    (mj.OptionError("--x", 1.0, "must be > 2"), "--x = 1.0: must be > 2"),
    (mj.DataError("the log cannot\nsupport A"), "the log cannot support A"),
    (FileNotFoundError(2, "No such file or directory", "a.mcap"), "[Errno 2] No such file or directory: 'a.mcap'"),
])
def test_top_level_prints_user_errors_as_one_line(exc, text, monkeypatch, capsys):
    monkeypatch.setattr(_paper, "run", failing_run(exc))
    assert main(["paper"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"mecanum-jax paper: error: {text}"]


@pytest.mark.parametrize("exc", [KeyError("A"), mj.OptionError("--x", 1.0, "must be > 2")])
def test_debug_shows_the_traceback(exc, monkeypatch):
    monkeypatch.setattr(_paper, "run", failing_run(exc))
    with pytest.raises(type(exc)):
        main(["--debug", "paper"])

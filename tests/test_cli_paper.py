import re

import pytest

from mecanum_jax.cli import main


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

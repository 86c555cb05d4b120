"""One rule for every command's outputs and for the inputs that size its work, tried with hostile input.

An existing output is refused without ``--overwrite`` and replaced with it; a device, a FIFO or a
folder is refused and left as it was; a full disk names the output and leaves nothing behind;
rates that would size arrays beyond memory, seeds out of range, a bad ``--from-fit``, a room
that fits only at another yaw and a negative ``--start`` each give one line.
"""

import errno
import json
import os
import pathlib
import stat

import pytest

import mecanum_jax as mj
from mecanum_jax import OutputError, cli
from mecanum_jax.internal import atomic_write, check_output, write_text

DATA = pathlib.Path(__file__).resolve().parents[1] / "data"
LOG = DATA / "turn_rolling.mcap"
SIM = ["--duration", "1.1", "--rate", "50", "--substeps", "1"]
EXCITE = ["--duration", "4", "--steps", "0", "--starts", "1", "--baseline", "0", "--harmonics", "4",
          "--model", "paper"]
CHEAP_FAIL = ["--torque", "0.001"]  # excite: refused at the torque limit, before anything is compiled


def _fit(tmp_path) -> pathlib.Path:
    p = mj.ModelParams.paper()
    A, B, C, f = (float(getattr(p, n)) for n in "ABCf")
    values = {"A": A, "B": B, "C": C, "f": f, "2A+C": 2 * A + C, "4B+C": 4 * B + C,
              "Nf": 8 * A / (float(p.R) + float(p.r)) ** 2 * float(p.g) / 4 * f}
    est = {k: {"value": v, "std": 1e-3 * v, "ci95": [0.99 * v, 1.01 * v], "identified": True}
           for k, v in values.items()}
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({"kind": "fit", "model": "rolling",
                               "geometry": {g: float(getattr(p, g)) for g in ("R", "r", "sx", "sy")},
                               "params": {k: est[k] for k in "ABCf"},
                               "combinations": {k: est[k] for k in ("2A+C", "4B+C", "Nf")}}))
    return fit


# (command line before the output, the output option); each command line fails cheaply, or
# succeeds, once past the output check
COMMANDS = {
    "paper --out": (lambda d: ["paper", "--duration", "0.01"], "--out"),
    "simulate --out": (lambda d: ["simulate", *SIM], "--out"),
    "identify --json": (lambda d: ["identify", str(d / "missing.mcap"), "--no-progress"], "--json"),
    "identify --plot": (lambda d: ["identify", str(d / "missing.mcap"), "--no-progress"], "--plot"),
    "calibrate --json": (lambda d: ["calibrate", str(d / "missing.mcap")], "--json"),
    "calibrate --plot": (lambda d: ["calibrate", str(d / "missing.mcap")], "--plot"),
    "excite --out": (lambda d: ["excite", *EXCITE, *CHEAP_FAIL], "--out"),
    "excite --csv": (lambda d: ["excite", *EXCITE, *CHEAP_FAIL], "--csv"),
    "excite --json": (lambda d: ["excite", *EXCITE, *CHEAP_FAIL], "--json"),
    "excite --plot": (lambda d: ["excite", *EXCITE, *CHEAP_FAIL], "--plot"),
    "export --mjcf": (lambda d: ["export", str(_fit(d))], "--mjcf"),
    "export --urdf": (lambda d: ["export", str(_fit(d))], "--urdf"),
    "export --controller-yaml": (lambda d: ["export", str(_fit(d))], "--controller-yaml"),
    "export --sdf": (lambda d: ["export", str(_fit(d))], "--sdf"),
}
SUFFIX = {"--plot": ".png", "--json": ".json", "--csv": ".csv", "--mjcf": ".xml", "--urdf": ".urdf",
          "--controller-yaml": ".yaml", "--sdf": ".sdf"}


def _target(name: str, d: pathlib.Path) -> pathlib.Path:
    what = COMMANDS[name][1]
    cmd = name.split()[0]
    return d / (f"out_{cmd}" + SUFFIX.get(what, ".png" if cmd == "paper" else ".mcap"))


def _error(capsys, argv) -> str:
    rc = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err and "Traceback" not in "\n".join(err), (rc, err)
    return err[-1]


@pytest.mark.parametrize("name", list(COMMANDS))
def test_an_existing_output_is_refused_without_overwrite(name, tmp_path, capsys):
    argv, what = COMMANDS[name]
    out = _target(name, tmp_path)
    out.write_text("earlier")
    line = _error(capsys, [*argv(tmp_path), what, out])
    assert f"{out}: {what} exists; pass --overwrite to replace it" in line, line
    assert out.read_text() == "earlier"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []  # no temporary


@pytest.mark.parametrize("name", [n for n in COMMANDS if not n.startswith(("simulate", "export", "paper"))])
def test_overwrite_lets_the_run_go_past_the_output_check(name, tmp_path, capsys):
    """With ``--overwrite`` the command goes on (to an error of its own, cheap), the file as it was."""
    argv, what = COMMANDS[name]
    out = _target(name, tmp_path)
    out.write_text("earlier")
    line = _error(capsys, [*argv(tmp_path), what, out, "--overwrite"])
    assert "--overwrite" not in line and str(out) not in line, line
    assert out.read_text() == "earlier"


def test_overwrite_replaces_simulate_and_export_outputs(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    log.write_text("earlier")
    assert cli.main(["simulate", *SIM, "--out", str(log), "--overwrite"]) == 0
    assert log.read_bytes().startswith(b"\x89MCAP")
    fit = _fit(tmp_path)
    outs = {w: tmp_path / f"robot{SUFFIX[w]}" for w in ("--urdf", "--controller-yaml", "--sdf")}
    for p in outs.values():
        p.write_text("earlier")
    argv = ["export", str(fit)] + [x for w, p in outs.items() for x in (w, str(p))]
    assert cli.main(argv) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert cli.main([*argv, "--overwrite"]) == 0
    assert all(p.read_text() != "earlier" for p in outs.values())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit.json", "robot.sdf", "robot.urdf", "robot.yaml",
                                                          "run.mcap"]


def test_montecarlo_result_files_of_no_study_need_overwrite(tmp_path, capsys):
    out = tmp_path / "study"
    out.mkdir()
    (out / "summary.json").write_text("earlier")
    line = _error(capsys, ["montecarlo", "--robots", "2", "--out", out])
    assert "--out summary.json exists; pass --overwrite" in line, line
    fit = _fit(tmp_path)
    line = _error(capsys, ["montecarlo", "--robots", "2", "--out", out, "--overwrite", "--from-fit", fit,
                           "--geometry", "R=0.05,r=0.01,sx=0.1,sy=0.1"])  # past the check: refused later
    assert "--geometry" in line and "--overwrite" not in line, line
    assert (out / "summary.json").read_text() == "earlier"


def test_two_outputs_naming_one_file_are_refused(tmp_path, capsys):
    f = tmp_path / "plan.out"
    line = _error(capsys, ["excite", *EXCITE, "--json", f, "--csv", f])
    assert "--json is also --csv: give each output its own file" in line, line
    assert not f.exists()


# ---- outputs that are not regular files -------------------------------------------------


def _fifo(d: pathlib.Path) -> pathlib.Path:
    p = d / "pipe"
    os.mkfifo(p)
    return p


def _device(d: pathlib.Path) -> pathlib.Path:
    """A character device like /dev/full (major 1, minor 7), made in the test's own folder."""
    p = d / "full"
    try:
        os.mknod(p, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    except (PermissionError, AttributeError):
        pytest.skip("making a device node needs root")
    return p


def _folder(d: pathlib.Path) -> pathlib.Path:
    p = d / "folder.out"
    p.mkdir()
    return p


SPECIAL = {"fifo": (_fifo, "a FIFO"), "device": (_device, "a character device"), "folder": (_folder, "folder")}


def _identity(p: pathlib.Path):
    st = os.lstat(p)
    return st.st_ino, st.st_mode, st.st_rdev


@pytest.mark.parametrize("kind", list(SPECIAL))
@pytest.mark.parametrize("name", list(COMMANDS))
def test_a_device_fifo_or_folder_is_refused_and_left_alone(name, kind, tmp_path, capsys):
    make, words = SPECIAL[kind]
    argv, what = COMMANDS[name]
    target = make(tmp_path)
    before = _identity(target)
    line = _error(capsys, [*argv(tmp_path), what, target, "--overwrite"])  # refused even so
    assert str(target) in line and what in line and words in line, line
    assert _identity(target) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("path", ["/dev/full", "/dev/null"])
def test_system_devices_are_refused_by_the_check_and_the_writer(path, capsys):
    if not os.path.exists(path):
        pytest.skip(f"no {path}")
    before = _identity(pathlib.Path(path))
    with pytest.raises(OutputError, match="a character device, not a regular file"):
        check_output(path, what="--json")  # (a command checks first: nothing reaches the writer)
    line = _error(capsys, ["simulate", *SIM, "--out", path, "--overwrite"])
    assert f"{path}: --out is a character device" in line, line
    assert _identity(pathlib.Path(path)) == before


@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_the_writer_itself_refuses_what_is_not_a_regular_file(kind, tmp_path):
    target = SPECIAL[kind][0](tmp_path)
    before = _identity(target)
    with pytest.raises(OutputError, match="not a regular file|is a folder"):
        with atomic_write(target, "w") as fh:  # refused before any temporary is made
            fh.write("x")
    assert _identity(target) == before and [p.name for p in tmp_path.iterdir()] == [target.name]


def test_the_writer_refuses_a_fifo_made_while_writing(tmp_path):
    target = tmp_path / "late.json"
    with pytest.raises(OutputError, match="FIFO"):
        with atomic_write(target, "w") as fh:
            fh.write("x")
            os.mkfifo(target)
    assert stat.S_ISFIFO(os.lstat(target).st_mode)
    assert [p.name for p in tmp_path.iterdir()] == ["late.json"]


# ---- a full disk ---------------------------------------------------------------------------


def _full_disk(monkeypatch):
    def fsync(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", fsync)


def test_a_full_disk_names_the_output_and_leaves_nothing(tmp_path, monkeypatch):
    target = tmp_path / "fit.json"
    target.write_text("earlier")
    _full_disk(monkeypatch)
    with pytest.raises(OutputError) as e:
        write_text(target, "new")
    assert str(e.value).startswith(f"{target}: cannot be written (No space left on device)")
    assert target.read_text() == "earlier" and [p.name for p in tmp_path.iterdir()] == ["fit.json"]


def test_a_full_disk_is_one_line_naming_the_output(tmp_path, monkeypatch, capsys):
    fit = _fit(tmp_path)
    out = tmp_path / "robot.urdf"
    _full_disk(monkeypatch)
    line = _error(capsys, ["export", fit, "--urdf", out])
    assert line == (f"mecanum-jax export: error: {out}: cannot be written (No space left on device); nothing "
                    "was written there (an earlier file is left as it was)"), line
    log = tmp_path / "run.mcap"
    line = _error(capsys, ["simulate", *SIM, "--out", log])
    assert f"{log}: cannot be written (No space left on device)" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit.json"]


def test_a_failed_write_in_the_body_names_the_output(tmp_path):
    target = tmp_path / "fig.png"

    class Full:
        def write(self, data):
            raise OSError(errno.EFBIG, os.strerror(errno.EFBIG))

    with pytest.raises(OutputError, match=f"{target}: cannot be written .File too large."):
        with atomic_write(target, "wb"):
            Full().write(b"x")
    assert list(tmp_path.iterdir()) == []


# ---- inputs that size the work, seeds, --from-fit, the room, a negative --start ------------


@pytest.mark.parametrize("argv,words", [
    (["excite", "--log-rate", "1e6"], ["--log-rate = 1000000.0", "GiB", "1e+06 allowed"]),
    (["excite", "--log-rate", "1e5"], ["--log-rate = 100000.0", "3e+06 samples"]),
    (["excite", "--rate", "1e6"], ["--rate = 1000000.0", "samples"]),
    (["excite", "--duration", "1e6"], ["--log-rate", "--duration 1e+06 s"]),
    (["excite", "--harmonics", "5000"], ["--harmonics = 5000", "half the --log-rate"]),
    (["simulate", "--rate", "1e6", "--out", "x.mcap"], ["--rate = 1000000.0", "GiB"]),
])
def test_rates_that_would_exhaust_memory_are_one_line(argv, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = _error(capsys, argv)
    for w in words:
        assert w in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("seed", ["-1", str(2**32), "1e3", "99999999999999999999"])
def test_excite_seed_is_bounded_as_simulate_s(seed, capsys):
    with pytest.raises(SystemExit):
        cli.main(["excite", *EXCITE, "--seed", seed])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "argument --seed" in err and "4294967295" in err, err


def test_excite_largest_seed_is_taken(capsys):
    line = _error(capsys, ["excite", *EXCITE, "--seed", str(2**32 - 1), *CHEAP_FAIL])
    assert "torque limit" in line, line


@pytest.mark.parametrize("text,words", [
    ("{not json", ["--from-fit", "is not JSON"]),
    ("{}", ["--from-fit", "missing parameter(s) A, B, C, f"]),
    (json.dumps({"kind": "calibration", "params": {}}), ["--from-fit", "calibration result, not an identify fit"]),
    (json.dumps({"params": {"A": "x"}}), ["--from-fit", "missing parameter(s)"]),
])
def test_excite_from_fit_garbage_blames_from_fit(text, words, tmp_path, capsys):
    fit = tmp_path / "garbage.json"
    fit.write_text(text)
    line = _error(capsys, ["excite", *EXCITE, "--from-fit", fit])
    for w in words:
        assert w in line, line
    assert "--params" not in line, line


def test_a_room_that_fits_only_turned_suggests_the_start_yaw(capsys):
    # the paper's footprint is 0.29 x 0.366 m: across a 3 x 0.33 m corridor only turned
    line = _error(capsys, ["excite", *EXCITE, "--room", "3x0.33"])
    assert "fits only turned 90 degrees: start at yaw 1.5708 rad" in line, line
    assert "(x, y, yaw = 1.5, 0.165, 1.5708)" in line, line
    line = _error(capsys, ["excite", *EXCITE, "--room", "0.35x3", "--start", "0.175,1.5,1.5708"])
    assert "at yaw 1.5708 rad; it fits unturned: start at yaw 0.0000 rad" in line, line


def test_the_library_says_the_same(capsys):
    import identification as idf
    from identification.design import DesignOptions, Limits

    with pytest.raises(mj.OptionError, match="only turned 90 degrees: start at yaw 1.5708"):
        idf.design_excitation(mj.ModelParams.paper(), DesignOptions(duration=4, steps=0, starts=1, baseline=0),
                              Limits(room=(3.0, 0.33)), model="paper")


@pytest.mark.slow
def test_the_suggested_start_yaw_designs_a_plan(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert cli.main(["excite", *EXCITE, "--room", "3x0.33", "--start", "1.5,0.165,1.5708", "--json",
                     str(out)]) == 0
    assert json.loads(out.read_text())["start"] == [1.5, 0.165, 1.5708]


@pytest.mark.parametrize("start", ["-1,0,0", "-0.5,1,0", "-.5,1,0"])
def test_a_negative_start_parses_without_equals(start, capsys):
    line = _error(capsys, ["excite", *EXCITE, "--room", "3x3", "--start", start])
    assert "lies outside the room" in line and "expected one argument" not in line, line


def test_a_negative_value_after_an_abbreviated_option(capsys):
    with pytest.raises(SystemExit):  # --yaw is --yaw-rate: its value read, and refused by its own check
        cli.main(["excite", *EXCITE, "--yaw", "-1"])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "argument --yaw-rate: '-1' must be > 0" in err, err


def test_negative_numbers_in_exponent_form_parse(monkeypatch):
    from mecanum_jax.cli import _paper

    seen = {}

    def run(args):
        seen.update(alpha=args.alpha, beta=args.beta)
        return 0

    monkeypatch.setattr(_paper, "run", run)
    assert cli.main(["paper", "--alpha", "-1e-3", "--beta", "-2.5e-1"]) == 0
    assert seen == {"alpha": -1e-3, "beta": -0.25}


def test_the_library_writers_refuse_a_fifo(tmp_path):
    import numpy as np

    from identification import export
    from mecanum_jax.logs import write_plan

    fit = json.loads(_fit(tmp_path).read_text())
    robot = export.robot_from(fit=fit)
    fifo = _fifo(tmp_path)
    before = _identity(fifo)
    t = np.linspace(0.0, 1.0, 11)
    for write in (lambda p: export.export_urdf(robot, p), lambda p: export.export_sdf(robot, p),
                  lambda p: export.export_controller_yaml(robot, p), lambda p: export.export_mjcf(robot, p),
                  lambda p: write_plan(p, t, np.zeros((11, 3)))):
        with pytest.raises(OutputError, match="a FIFO"):
            write(fifo)
        assert _identity(fifo) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit.json", "pipe"]


def test_identify_per_log_checks_the_figures_it_writes(tmp_path, capsys):
    fig = tmp_path / "fig.png"
    logs = [str(tmp_path / "a.mcap"), str(tmp_path / "b.mcap")]
    fig.write_text("not written in --per-log mode")
    line = _error(capsys, ["identify", *logs, "--per-log", "--no-progress", "--plot", fig])
    assert "fig.png" not in line, line  # past the output check (the logs are missing)
    (tmp_path / "fig_1.png").write_text("earlier")
    line = _error(capsys, ["identify", *logs, "--per-log", "--no-progress", "--plot", fig])
    assert f"{tmp_path / 'fig_1.png'}: --plot exists; pass --overwrite" in line, line

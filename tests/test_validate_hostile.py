"""Held-out validation against hostile input: a part of the training log, a log given twice,
``--validate`` repeated, NaN efforts, bad horizons."""

import dataclasses
import sys

import numpy as np
import pytest

import identification as idf
from identification._overlap import AGREE_REL_OTHER, MIN_SHARED, row_hashes, same_time, shared_samples
from mecanum_jax import DataError, OptionError, cli
from mecanum_jax.logs import Sensor, read_log

DURATION, RATE = 4.0, 100.0  # s, Hz: short logs


def _crop(lg, a, b, restart=False):
    """Samples a..b of ``lg`` (in memory, as a user would cut them), from 0 s when ``restart``."""
    t = lg.t[a:b] - (lg.t[a] if restart else 0.0)
    start = lg.start_ns + (int(round(lg.t[a] * 1e9)) if restart else 0)
    return dataclasses.replace(lg, t=t, phi=lg.phi[a:b], dphi=lg.dphi[a:b], tau=lg.tau[a:b], digest="",
                               start_ns=start, source="cut.mcap")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile")
    for name, seed in (("train", 1), ("held", 2), ("held2", 3)):
        assert cli.main(["simulate", "--noise", "realistic", "--duration", str(DURATION), "--rate", str(RATE),
                         "--seed", str(seed), "--out", str(d / f"{name}.mcap")]) == 0
    return d


@pytest.fixture(scope="module")
def fitted():
    train = idf.synthetic_log(duration=DURATION, rate=RATE, sensor=Sensor.realistic(), seed=1)
    held = idf.synthetic_log(duration=DURATION, rate=RATE, sensor=Sensor.realistic(), seed=2)
    return idf.fit(train), train, held


@pytest.mark.parametrize("a,b,restart", [(0, 200, False), (100, 300, True), (150, 400, False)])
def test_a_cut_of_the_training_log_is_refused(files, a, b, restart):
    train = read_log(files / "train.mcap")
    cut = _crop(train, a, b, restart)
    with pytest.raises(DataError, match=r"cut\.mcap: shares \d+ samples with the training log .*train\.mcap") as e:
        idf.check_held_out(cut, train)
    assert f"that log's from {a}" in str(e.value) and "\n" not in str(e.value)


def test_the_same_recording_read_again_is_refused(files):
    train = read_log(files / "train.mcap")
    for again in (read_log(files / "train.mcap", resample="linear"), read_log(files / "train.mcap", clock="log")):
        with pytest.raises(DataError, match="with the same wheel rates .the same recording."):
            idf.check_held_out(again, train)
    # another run on the same simulated clock is a held-out log
    idf.check_held_out(read_log(files / "held.mcap"), train)


def test_a_held_out_log_given_twice_is_refused(files):
    train, held = read_log(files / "train.mcap"), read_log(files / "held.mcap")
    with pytest.raises(DataError, match="held.mcap: holds the same data as the held-out log .*held.mcap"):
        idf.check_held_out([held, held], train)


def test_validate_repeated_takes_every_log(files, tmp_path, capsys, monkeypatch):
    seen = []
    orig = idf.FitResult.validate

    def spy(self, logs, **kw):
        seen.append([lg.source for lg in logs])
        return orig(self, logs, **kw)

    monkeypatch.setattr(idf.FitResult, "validate", spy)
    rc = cli.main(["identify", str(files / "train.mcap"), "--no-progress", "--validate", str(files / "held.mcap"),
                   "--validate", str(files / "held2.mcap")])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert len(seen) == 1 and [s.rsplit("/", 1)[-1] for s in seen[0]] == ["held.mcap", "held2.mcap"]
    assert "held.mcap" in out and "held2.mcap" in out
    rc = cli.main(["identify", str(files / "train.mcap"), "--no-progress", "--validate", str(files / "held.mcap"),
                   "--validate", str(files / "held.mcap")])
    assert rc == 2 and "give each held-out log once" in capsys.readouterr().err


def test_nan_efforts_are_named(files, tmp_path, capsys):
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from _logs_util import write_joint_log

    n = 1200
    _, _, _, tau = write_joint_log(tmp_path / "ok.mcap", n=n)
    tau = np.array(tau, float)
    tau[300:360] = np.nan
    write_joint_log(tmp_path / "nan.mcap", n=n, tau=tau)
    rc = cli.main(["identify", str(files / "train.mcap"), "--no-progress", "--validate", str(tmp_path / "nan.mcap")])
    err = capsys.readouterr().err
    assert rc == 2 and "2 segments" in err and "60 sample(s) with NaN/inf values (effort)" in err, err
    assert len(err.strip().splitlines()) == 1


def test_validate_refuses_overlap_and_bad_horizons(fitted):
    r, train, held = fitted
    with pytest.raises(DataError, match="shares 150 samples with the training log"):
        r.validate(_crop(train, 50, 200, True))
    with pytest.raises(DataError, match="given|once"):
        r.validate([held, held])
    for bad, match in ((5, "sequence of window lengths"), ((1, "x"), "numbers of seconds .'x' is not."),
                       ("5", "sequence"), ((), "positive"), ((1.0, -2.0), "positive"), ((1.0, True), "True")):
        with pytest.raises(OptionError, match=match):
            r.validate(held, horizons=bad)
    nan = dataclasses.replace(held, tau=held.tau.copy(), digest="")
    nan.tau[100:110] = np.nan
    with pytest.raises(DataError, match="effort"):
        r.validate(nan)
    v = r.validate(held, horizons=(1, 2.0))  # ints are seconds too
    assert [h.horizon_s for h in v.horizons] == [1.0, 2.0, None]


def test_shared_samples_units():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(300, 4))
    assert shared_samples(a[40:140], a) == (100, 0, 40)
    assert shared_samples(a, a[40:140]) == (100, 40, 0)
    assert shared_samples(rng.normal(size=(100, 4)), a) is None
    assert shared_samples(np.zeros((100, 4)), np.zeros((300, 4))) is None  # at rest: nothing to match
    assert shared_samples(a[:MIN_SHARED - 1], a) is None
    assert len(set(row_hashes(a).tolist())) == 300
    t = np.arange(300) * 0.01
    sig = np.sin(np.outer(t, [1, 2, 3, 4]))
    assert same_time(t[:100], sig[:100] + 0.01, t, sig, 0.0, 0.01) is not None
    assert same_time(t[:100], sig[:100], t, sig, 5.0, 0.01) is None  # after the training log ends
    assert same_time(t[:100], np.cos(np.outer(t[:100], [5, 6, 7, 8])), t, sig, 0.0, 0.01) is None
    # another robot driving the same plan at the same time (rates 5% apart): only the same
    # file's logs are held to the loose bar
    assert same_time(t[:100], 1.05 * sig[:100], t, sig, 0.0, 0.01) is not None
    assert same_time(t[:100], 1.05 * sig[:100], t, sig, 0.0, 0.01, agree=AGREE_REL_OTHER) is None


@pytest.mark.parametrize("sensor,lo,hi", [(None, 0.0, 2e-3), (Sensor.realistic(), 0.0095, 0.0120),
                                          (Sensor(velocity_std=0.05), 0.047, 0.053)])
def test_noise_estimate_is_honest(sensor, lo, hi):
    """A noise-free log's estimate is near zero (it was 0.012 rad/s: the motion's curvature and
    the friction's kinks read as noise); 0.01 and 0.05 rad/s noise read as such."""
    from identification._data import noise_std

    for model in ("paper", "rolling"):
        lg = idf.synthetic_log(duration=DURATION, rate=200.0, model=model, sensor=sensor, seed=3)
        assert lo <= noise_std(lg.dphi, lg.dt) <= hi, (model, noise_std(lg.dphi, lg.dt))

"""The structure search's candidates are cheap: what they share, and that it changes nothing.

The search validates and cuts the logs once for all its candidates, fits each only as far as its
table row needs (``_ranking``: no covariance, no noise-model intervals, no sensitivities), builds
the whole result of the chosen candidate only, and goes on with its paused fit rather than
fitting it again: counted here (validations, window cuts, whole results, traces of the compiled
programs), not timed. And the rows and the chosen fit are what whole fits give: a candidate's row
equals the row of its whole fit, and the chosen fit is, to the last bit, one fit to the base's
tolerance. A short log (test_structure.py's shapes: their compiled programs, one worker).
"""

from __future__ import annotations

import collections
import dataclasses

import jax
import numpy as np
import pytest

import identification as idf
import mecanum_jax as mj
from identification import _fit, _solver, _structure
from mecanum_jax.logs import Sensor

jax.config.update("jax_enable_x64", True)

SHORT, RATE = 10.0, 125.0  # test_structure.py's shapes
RMS_RATE = 30.35  # RMS wheel rate of the default multisine at the paper's robot [rad/s]


@pytest.fixture(scope="module")
def viscous():
    p = mj.ModelParams.paper()
    p = dataclasses.replace(p, b=np.asarray(float(mj.normal_force(p)) * float(p.f) / RMS_RATE))
    lg = idf.synthetic_log(p, duration=SHORT, rate=RATE, sensor=Sensor.realistic(), seed=1)
    return lg, idf.fit(lg)


def _counting(monkeypatch, counts, module, name):
    real = getattr(module, name)

    def counted(*a, **k):
        counts[name] += 1
        return real(*a, **k)

    monkeypatch.setattr(module, name, counted)


def test_candidates_share_the_prepared_logs_and_programs(viscous, monkeypatch):
    """One validation and one window cut for all candidates, one whole result (the chosen one's),
    and a second search of the same log compiles nothing."""
    lg, base = viscous
    counts = collections.Counter()
    for name in ("validate_log", "make_windows", "build_results"):
        _counting(monkeypatch, counts, _fit, name)
    s = idf.structure_search(lg, base, extensions=("viscous", "delay"))
    assert s.chosen is not None and s.chosen.flag == "--viscous scalar"
    assert counts == {"validate_log": 1, "make_windows": 1, "build_results": 1}
    assert [c.result is not None for c in s.candidates] == [True, False]  # whole: the chosen one only
    traces = dict(_solver.TRACES)
    again = idf.structure_search(lg, base, extensions=("viscous", "delay"))
    assert _solver.TRACES == traces  # every program the candidates and the chosen fit run was compiled
    assert [c.to_dict() | {"time_s": 0} for c in again.candidates] == [c.to_dict() | {"time_s": 0}
                                                                        for c in s.candidates]


def test_rows_and_chosen_fit_are_the_whole_fits(viscous):
    """A candidate's row (ranked without its whole result) is the row of its whole fit to where
    it stopped (``DECIDED_RTOL`` where decided, else ``SEARCH_RTOL``), and the chosen fit (resumed
    from its pause) is one fit to the base's tolerance from the same start, to the last bit."""
    lg, base = viscous
    s = idf.structure_search(lg, base, extensions=("viscous", "delay"))
    start = _structure._start(base, {})
    given = idf.FitOptions(initial="given", continuation=False, progress=False)
    row = s.candidates[1]
    decided = row.misfit and row.residual_vs_noise > _structure.DECIDED * 3.0
    rtol = _structure.DECIDED_RTOL if decided else _structure.SEARCH_RTOL  # where its fit stopped
    delay = idf.fit(lg, given.replace(delay=True, rtol=rtol), init=start)
    whole = _structure._row("delay", "--delay", delay, base, 0.0)
    assert row.flag == "--delay" and row.result is None
    assert (row.parameters, row.residual_vs_noise, row.misfit, row.tests_passed) == (
        whole.parameters, whole.residual_vs_noise, whole.misfit, whole.tests_passed)
    assert row.moves == pytest.approx(whole.moves, rel=1e-12, abs=0)
    plain = idf.fit(lg, given.replace(viscous="scalar"), init=start)
    r = s.chosen.result
    assert r.fit["fitted_values"] == plain.fit["fitted_values"]
    assert r.fit["iterations"] == plain.fit["iterations"] and r.fit["cost_history"] == plain.fit["cost_history"]
    assert {k: e.ci95 for k, e in r.params.items()} == {k: e.ci95 for k, e in plain.params.items()}


def test_a_paused_run_resumes_as_one_run(viscous):
    """``Solver.run(..., pause=)`` then ``resume`` iterates exactly as one run to ``rtol`` (or as
    one run paused at a finer ``pause``)."""
    lg, _ = viscous
    opts = idf.FitOptions(initial="given", continuation=False, progress=False, viscous="scalar")
    with jax.enable_x64(True):
        prep = _fit.prepare([lg], opts, None)
        one = _fit.solve(prep, opts.checked(), None, None, None, None, None)
        paused = _fit.solve(prep, opts.checked(), None, None, None, None, None, pause=1e-3)
        assert paused.paused is not None and paused.run.solver.iterations < one.run.solver.iterations
        went_on = _fit.resume(paused)
        finer = _fit.solve(prep, opts.checked(), None, None, None, None, None, pause=1e-6)
        on_to_finer = _fit.resume(paused, 1e-6)
    assert went_on.run.history == one.run.history
    assert np.array_equal(np.asarray(went_on.run.solver.z), np.asarray(one.run.solver.z))
    assert on_to_finer.run.history == finer.run.history  # paused again where one run to 1e-6 pauses
    assert np.array_equal(np.asarray(on_to_finer.run.solver.z), np.asarray(finer.run.solver.z))

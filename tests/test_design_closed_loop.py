"""Closed-loop check of a design's prediction: robots 10-30% off the nominal track the plan with
``mecanum_jax.montecarlo``'s computed-torque controller (the nominal model), their logs
(with the plan's sensor noise) go through ``identification.fit``, and the fitted 95% intervals
and the estimates' spread are compared with the truth and with the plan's predicted std (for
each robot: ``ExcitationPlan.predict_for``; the nominal's is printed beside).

The slow test is the acceptance run (20 seeds, a 20 s plan for the rolling model; seed 0's
plant has viscous wheel friction, seed 1's a 5 ms effort delay, which the model lacks); the
fast twin runs two seeds (plants the model describes) of the small printed-model plan of
``test_design`` (the same compiled program), with a looser check against the prediction.
"""

import numpy as np
import pytest
from _design_util import closed_loop_log, estimate_of, perturbed, small_plan, truth_of

import identification as idf
import mecanum_jax as mj
from identification._uncertainty import Z95

SPREAD_FACTOR = 1.5  # the bound: RMS error about the truth within 1.5 x predicted std


def _run(plan, model, seeds, viscous_seed=None, delay_seed=None):
    rows = []
    for seed in seeds:
        p_true = perturbed(plan.nominal, seed)
        if seed == viscous_seed:  # viscous wheel friction, about 20% of N f at 5 rad/s
            p_true = p_true.replace(b=0.2 * float(mj.normal_force(p_true) * p_true.f) / 5.0)
        log, states = closed_loop_log(plan, p_true, model=model, seed=seed,
                                      delay_substeps=5 if seed == delay_seed else 0)
        tau_max = plan.limits.torque
        assert np.abs(log.tau).max() <= tau_max + 1e-12  # the controller's clip holds
        _footprint_inside(plan, states)
        res = idf.fit(log, model=model)
        own = plan.predict_for(p_true)  # the prediction for this robot on this plan
        row = {}
        for n in plan.predicted:
            e = estimate_of(res, n)
            tr = truth_of(p_true, n)
            assert e.identified, (seed, n, res.verdict)
            row[n] = (np.log(e.value / tr), e.ci95[0] <= tr <= e.ci95[1], own[n].rel_std)
        rows.append((seed, row))
    return rows


def _footprint_inside(plan, states):
    L, W = plan.footprint
    x, y, b = (np.asarray(a) for a in (states.x_S, states.y_S, states.beta))
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        cx = x + np.cos(b) * sx * L / 2 - np.sin(b) * sy * W / 2
        cy = y + np.sin(b) * sx * L / 2 + np.cos(b) * sy * W / 2
        assert np.all((cx >= 0) & (cx <= plan.limits.room[0]) & (cy >= 0) & (cy <= plan.limits.room[1]))


def test_closed_loop_fast_twin():
    plan = small_plan()  # test_design.py's plan (designed once per process)
    rows = _run(plan, "paper", seeds=(0, 1))
    for n in plan.predicted:
        err = np.array([r[n][0] for _, r in rows])
        own = np.array([r[n][2] for _, r in rows])
        # the prediction's 95% interval (each robot's own) holds the truth at least once; the
        # fit's own interval is not the check here: on a 4 s log (4 windows) its cluster
        # covariance can be several times too narrow (N f: 0.05% against a 0.2% error)
        assert np.sum(np.abs(err) <= Z95 * own) >= 1, (n, err, own)
        assert np.all(np.abs(err) < 5 * plan.predicted[n].rel_std), (n, err)


@pytest.mark.slow
def test_closed_loop_coverage_20_seeds():
    opts = idf.DesignOptions(duration=20.0, steps=40, starts=3, baseline=0)
    plan = idf.design_excitation(mj.ModelParams.paper(), opts, model="rolling")
    rows = _run(plan, "rolling", seeds=range(20), viscous_seed=0, delay_seed=1)
    checks = []
    for n, pr in plan.predicted.items():
        err = np.array([r[n][0] for _, r in rows])
        cover = sum(r[n][1] for _, r in rows)
        # the spread the prediction is about: the 18 plants the model describes; the two with
        # what it lacks are reported beside (their error is a bias the noise model cannot predict)
        spread = float(np.sqrt(np.mean(err[2:] ** 2)))
        own = np.array([r[n][2] for _, r in rows])
        ratio = float(np.sqrt(np.mean((err[2:] / own[2:]) ** 2)))  # each against its own robot's
        print(f"{n}: covered {cover}/20, RMS log error {spread:.3g} (18 model plants), nominal's "
              f"predicted std {pr.rel_std:.3g} (ratio {spread / pr.rel_std:.3g}), RMS of error / "
              f"the robot's own predicted std {ratio:.3g}; viscous plant "
              f"{err[0]:+.3g} (covered {rows[0][1][n][1]}), delay plant {err[1]:+.3g} (covered "
              f"{rows[1][1][n][1]}); errors {np.array2string(err, precision=4)}")
        checks.append((n, cover, ratio))
    for n, cover, ratio in checks:
        assert cover >= 17, n
        assert ratio <= SPREAD_FACTOR, n

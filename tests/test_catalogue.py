"""The catalogue of mismatched plants: no confident wrong answer.

Each plant of ``tests/_catalogue.py`` (a realistic 20 s multisine log of a robot with one thing
the default fit lacks, or one value given to it wrong), on the paper and the rolling model:
either every target's truth is inside its interval, or the fit says its model lacks something
and the structure search names the flag that explains it (or, for a value given wrong, the
verdict names that value), and with that cure every target's truth is inside its interval.

"Every target inside" is judged on the case's simultaneous intervals: each target's 95% interval
widened by Bonferroni over the case's m targets (``z(1 - 0.025 / m) / z(0.975)``, x1.37 for 7):
a case with intervals exactly right then fails with probability at most 5%, where "every 95%
interval covers" would fail in about a quarter of the cases by chance alone. The table and the
coverage over seeds: ``benchmarks/catalogue.py`` (``benchmarks/RESULTS.md``).
"""

from __future__ import annotations

import os
import sys

import jax
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _catalogue import MODELS, PLANTS, run_case  # noqa: E402

jax.config.update("jax_enable_x64", True)

SHORT, RATE = 10.0, 125.0  # the fast twin's log: test_structure.py's shapes (their compiled programs)


def _check(row: dict) -> None:
    """No confident wrong answer; a value given wrong is named; a named cure covers every target
    (the case's simultaneous intervals)."""
    why = f"{row['outcome']}: outside {row['outside_family']!r}; {row.get('structure_verdict') or row['verdict']}"
    assert row["outcome"] != "CONFIDENT WRONG", why
    assert row["outcome"] != "flagged, no cure", why
    assert "assumption listed" not in row["outcome"], why
    if row["cure"] is not None:
        assert row["covered_with_cure_family"], f"with {row['cure']}: outside {row['outside_with_cure_family']!r}"


# Known gaps (strict xfail, so that a fix shows up as an unexpected pass): none at seed 0. The
# former ones were a weak wheel (no extension explained it: now --per-wheel-gain), two exact-model
# cures with one target just outside its 95% interval (viscous 500% on the paper model, B at 1.06
# half-widths; the bias, N f at 1.08: chance, inside the simultaneous intervals, and covered at
# seeds 1-3) and exact Coulomb friction (--smoothing 40 is not sgn: biases of 0.1-0.9% in 3 of 7
# seeds, which the sharpness's uncertainty the verdict advises, --smoothing-std 100%, holds).
GAPS: dict[tuple[str, str], str] = {}
CASES = [pytest.param(p, m, marks=pytest.mark.xfail(strict=True, reason=GAPS[p, m])) if (p, m) in GAPS
         else (p, m) for p in PLANTS for m in MODELS]


@pytest.mark.slow
@pytest.mark.parametrize(("plant", "model"), CASES, ids=[f"{p}-{m}" for p in PLANTS for m in MODELS])
def test_catalogue(plant, model):
    """The 20 s realistic log of each plant, each model: covered, or flagged with a cure that covers."""
    _check(run_case(plant, model))


@pytest.mark.parametrize(("plant", "model"), [("right", "paper"), ("R+3", "rolling")])
def test_catalogue_short(plant, model):
    """The fast twin: a 10 s log at 125 Hz of the right model (covered) and of a wheel radius 3%
    off the geometry given ("model fits", the verdict naming R; with ``assumption_std={"R": 0.03}``
    covered)."""
    row = run_case(plant, model, duration=SHORT, rate=RATE)
    _check(row)
    if plant == "right":
        assert row["outcome"] == "covered" and row["cure"] is None
    else:
        assert row["outcome"] == "'model fits'; assumption named", row["verdict"]
        assert any(ln.startswith("ASSUMED EXACT: a 2% error in R moves") for ln in row["verdict"]), row["verdict"]
        assert row["cure"] == "assumption_std=R:0.03"

"""The plausibility checks of the reader, on the wheel data in wheel radians and rad/s.

* Samples beyond any physical robot's range (corrupt data) become NaN, i.e. dropped.
* Wheels that never turn are named (a dead encoder, a wrong joint).
* A velocity whose sign is the opposite of the positions' rate is named (a sign option).
"""

from __future__ import annotations

import numpy as np

_LIMITS = {"wheel angle": 1e9, "wheel rate": 1e4, "effort": 1e6}  # [rad], [rad/s], [N m or A]


def implausible_to_nan(phi, dphi, tau, warnings):
    """``(phi, dphi, tau)`` with the samples beyond ``_LIMITS`` set to NaN (``tau`` may be None)."""
    out = []
    for (name, lim), a in zip(_LIMITS.items(), (phi, dphi, tau), strict=True):
        if a is None:
            out.append(a)
            continue
        with np.errstate(invalid="ignore"):
            bad = np.abs(a) > lim
        if np.any(bad):
            warnings.append(f"{int(bad.any(axis=1).sum())} sample(s) with a {name} beyond "
                            f"{lim:g} treated as dropped")
            a = np.where(bad, np.nan, a)
        out.append(a)
    return out


def check_motion(dphi, warnings) -> None:
    """Warn when no wheel, or some wheel, never turns."""
    moves = np.nanmax(np.abs(np.nan_to_num(dphi)), axis=0, initial=0.0) > 0
    if not np.any(moves):
        warnings.append("the wheels never move (every rate is 0)")
    elif not np.all(moves):
        warnings.append(f"wheel(s) {[int(i) + 1 for i in np.nonzero(~moves)[0]]} never turn "
                        "(their rate is 0 throughout): a dead encoder or a wrong joint?")


def check_signs(phi, dphi, t_ns, warnings) -> None:
    """Warn for each wheel whose velocity has the opposite sign of its positions' rate."""
    step = max(1, len(phi) // 20000)  # a sign flip shows on a subsample
    phi, dphi, t_ns = phi[::step], dphi[::step], t_ns[::step]
    ok = np.all(np.isfinite(phi) & np.isfinite(dphi), axis=1)
    if ok.sum() < 10:
        return
    t = (t_ns[ok] - t_ns[ok][0]) * 1e-9
    rate = np.gradient(phi[ok], t, axis=0)
    for i in range(4):
        a, b = rate[:, i], dphi[ok][:, i]
        if np.std(a) > 0 and np.std(b) > 0 and np.corrcoef(a, b)[0, 1] < -0.5:
            warnings.append(f"wheel {i + 1}: velocity has the opposite sign of the position's "
                            "rate; check position_sign/velocity_sign (CLI: --position-sign, --velocity-sign)")

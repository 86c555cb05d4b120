"""Validation of a calibration by dead reckoning on logs (ideally ones not used in the fit).

From the ground-truth pose at the start of each ``horizon``-second window (windows restarted
every ``every`` seconds), the wheel increments are integrated with the forward kinematics
(2.16)-(2.18) of [HR2017] (``_model.integrate``); the end error is the distance between
the dead-reckoned capture body and the ground truth at the window's end, in metres and in
percent of the path the ground truth travelled (measured on a 0.1 s grid, so capture noise
does not lengthen it). Reported for the nominal parameters (nominal k and s, no heading offset,
lever arm or lateral scale) and the calibrated ones side by side, both with the calibrated time
offset (so the comparison is of the kinematics), plus the whole-run final error.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ._model import body_pose, centre_pose, integrate, physical

PATH_STEP = 0.1  # s: the ground-truth path length is measured on this grid


@jax.jit
def _dead_reckon(z, nominal, starts, dph):
    """End poses (x, y, yaw) of the capture body: starts (n, 3) body poses, dph (n, L, 4)."""
    p = physical(z, nominal)

    def one(s, d):
        x0 = centre_pose(p, s[0], s[1], s[2])
        x, y, b = integrate(p, x0, d)
        return jnp.stack(body_pose(p, x, y, b), axis=1)

    return jax.vmap(one)(starts, dph)


def _truth(pr, tq):
    return np.stack([np.interp(tq, pr.tg, v) for v in (pr.gx, pr.gy, pr.gyaw)], 1)


def _path(pr, a, b):
    tq = np.linspace(a, b, max(2, int(np.ceil((b - a) / PATH_STEP)) + 1))
    g = _truth(pr, tq)
    return float(np.sum(np.hypot(np.diff(g[:, 0]), np.diff(g[:, 1]))))


def _windows(pr, horizon, every, offset):
    dt = float(np.median(np.diff(pr.t)))
    L = int(round(horizon / dt))
    step = max(1, int(round(every / dt)))
    starts = [a for a in range(0, len(pr.t) - L, step)
              if pr.valid[a] and pr.valid[a + L]]
    return L, np.asarray(starts, int)


def dead_reckoning(pr, z, nominal, horizon: float = 10.0, every: float = 1.0, offset: float = 0.0):
    """Window end errors and the whole-run error of one prepared log for parameters ``z``.

    Returns a dict: ``t0`` (n,) window starts [s], ``error`` (n,) [m], ``path`` (n,) [m],
    ``final_error`` [m], ``final_path`` [m], ``run`` (T', 3) the whole-run dead-reckoned body
    poses and ``run_t`` their times.
    """
    L, starts = _windows(pr, horizon, every, offset)
    out = {"t0": pr.t[starts] if len(starts) else np.zeros(0)}
    zj, nom = jnp.asarray(z), jnp.asarray(nominal)
    if len(starts):
        idx = starts[:, None] + np.arange(L)[None]
        g0 = _truth(pr, pr.t[starts] + offset)
        ends = np.asarray(_dead_reckon(zj, nom, jnp.asarray(g0), jnp.asarray(pr.dph[idx])))[:, -1]
        g1 = _truth(pr, pr.t[starts + L] + offset)
        out["error"] = np.hypot(ends[:, 0] - g1[:, 0], ends[:, 1] - g1[:, 1])
        out["path"] = np.array([_path(pr, pr.t[a] + offset, pr.t[a + L] + offset) for a in starts])
    else:
        out["error"] = out["path"] = np.zeros(0)
    ok = np.flatnonzero(pr.valid)
    a, b = int(ok[0]), int(ok[-1])
    run = np.asarray(_dead_reckon(zj, nom, jnp.asarray(_truth(pr, pr.t[a:a + 1] + offset)),
                                  jnp.asarray(pr.dph[None, a:b])))[0]
    g_end = _truth(pr, pr.t[b:b + 1] + offset)[0]
    out["final_error"] = float(np.hypot(run[-1, 0] - g_end[0], run[-1, 1] - g_end[1]))
    out["final_path"] = _path(pr, pr.t[a] + offset, pr.t[b] + offset)
    out["run"], out["run_t"] = run, pr.t[a:b + 1]
    return out


def summarize(d: dict) -> dict:
    """Mean and p95 of the window errors [m] and [% of path], and the final error."""
    e, path = d["error"], d["path"]
    pct = 100.0 * e / np.maximum(path, 1e-9)
    moving = path > 0.05  # windows that travel under 5 cm have no meaningful percentage
    q = lambda a, f: float(f(a)) if len(a) else float("nan")  # noqa: E731
    return {"windows": int(len(e)), "mean_m": q(e, np.mean), "p95_m": q(e, lambda a: np.percentile(a, 95)),
            "mean_pct": q(pct[moving], np.mean), "p95_pct": q(pct[moving], lambda a: np.percentile(a, 95)),
            "final_m": d["final_error"], "final_pct": 100.0 * d["final_error"] / max(d["final_path"], 1e-9),
            "path_m": d["final_path"]}

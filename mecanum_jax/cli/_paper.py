"""``mecanum-jax paper``: the paper's own check (Section 5 of [HR2017]) with a figure of the
panels of its Figs 8-17."""

from __future__ import annotations

import argparse
import math
import pathlib

import mecanum_jax as mj


def add_parser(sub) -> None:
    p = sub.add_parser(
        "paper",
        help="reproduce the paper's Section 5 check (inverse then forward dynamics)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Along the Section 5 path, inverse kinematics and inverse dynamics (3.28) "
        "give the torques; forward dynamics in wheel space (3.29) and in the platform form "
        "(3.48)-(3.50) return the path. Prints the maximum errors and writes one figure.",
    )
    p.add_argument("--dt", type=float, default=1e-3, help="integrator step [s]")
    p.add_argument("--integrator", choices=("rk4", "heun", "euler"), default="rk4")
    p.add_argument("--precision", choices=("float64", "float32"), default="float64")
    p.add_argument("--alpha", type=float, default=mj.PathSpec.alpha, help="path angle [rad]")
    p.add_argument("--beta", type=float, default=mj.PathSpec.beta, help="platform angle [rad]")
    p.add_argument("--v-ust", type=float, default=0.5, help="set speed of (4.1) [m/s]")
    p.add_argument("--c", type=float, default=5.0, help="rate constant of (4.1) [1/s]")
    p.add_argument("--t-r", type=float, default=2.0, help="acceleration time of (4.1) [s]")
    p.add_argument("--t-h", type=float, default=8.0, help="braking time of (4.1) [s]")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    p.add_argument("--hold", choices=("function", "zoh", "linear"), default="function",
                   help="torque as a function of time, or sampled at dt and held")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("paper_check.png"),
                   help="figure file (png, pdf, svg)")
    p.set_defaults(func=run)


def run(args) -> int:
    import jax

    if args.precision == "float64":
        jax.config.update("jax_enable_x64", True)  # the CLI is an application; the library never does this
    import jax.numpy as jnp

    from mecanum_jax import ModelParams, PathSpec, section5_check

    if args.dt <= 0 or args.duration <= 0 or args.dt > args.duration:
        raise ValueError(f"need 0 < dt <= duration, got dt={args.dt}, duration={args.duration}")
    dtype = jnp.float64 if args.precision == "float64" else jnp.float32
    spec = PathSpec(args.alpha, args.beta, args.v_ust, args.c, args.t_r, args.t_h, args.duration)
    p = ModelParams.paper()
    hold = None if args.hold == "function" else args.hold
    res = section5_check(p, spec, args.dt, args.integrator, dtype, hold=hold)
    rest = section5_check(p, spec, args.dt, args.integrator, dtype, from_rest=True, hold=hold)
    print(f"Section 5 check: alpha={spec.alpha:.4f} rad, beta={spec.beta:.4f} rad, v_ust={spec.v_ust} m/s, "
          f"c={spec.c} 1/s, t_r={spec.t_r} s, t_h={spec.t_h} s, {spec.duration} s")
    print(f"integrator {args.integrator}, dt={args.dt} s, {args.precision}, torque: {args.hold}")
    print()
    cols = ("x_S", "y_S", "beta", "dx_S", "dy_S", "dbeta")
    units = ("[m]", "[m]", "[rad]", "[m/s]", "[m/s]", "[rad/s]")
    print(f"{'max |error|':<50}" + "".join(f"{c + ' ' + u:>15}" for c, u in zip(cols, units, strict=True)))
    for label, r in (("set state at t=0", res), ("from rest (paper's start)", rest)):
        for form, name in (("wheel", "wheel space (3.29)"), ("platform", "platform (3.48)-(3.50)")):
            e = r.errors[form]
            print(f"{name + ', ' + label:<50}" + "".join(f"{e[c]:>15.3e}" for c in cols))
    print()
    v0 = float(res.set_vel[0, 0] / math.cos(spec.alpha))
    print(f"the paper reports errors of order 1e-5 m; profile (4.1) at t=0: {v0:.2e} m/s")
    try:
        from ._paper_figure import paper_figure
    except ImportError:
        print("matplotlib not installed: no figure (pip install 'mecanum-jax[plot]')")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    paper_figure(res, p, args.out)
    print(f"figure: {args.out}")
    return 0

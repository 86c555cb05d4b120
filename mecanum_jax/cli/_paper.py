"""``mecanum-jax paper``: the paper's own check (Section 5 of [HR2017]) with a figure of the
panels of its Figs 8-17.

Parse, check every option and the output path (an existing file only with ``--overwrite``:
``mecanum_jax.cli._outputs``), compute, then write the figure atomically
(``mecanum_jax.internal.atomic_write``: an error or Ctrl-C leaves no partial file).
"""

from __future__ import annotations

import math

import mecanum_jax as mj
from mecanum_jax.cli._help import INTEGRATION, OUTPUTS, PATH, groups
from mecanum_jax.cli._outputs import add_overwrite
from mecanum_jax.internal import (  # the Section 5 constants: plain numbers, no JAX for --help
    ALPHA_SECTION5,
    BETA_SECTION5,
    C_PROFILE,
    DURATION,
    SECTION5_MAX_STEPS,
    T_H,
    T_R,
    V_UST,
)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "paper",
        help="reproduce the paper's Section 5 check (inverse then forward dynamics)",
        description="Along the Section 5 path, inverse kinematics and inverse dynamics (3.28) "
        "give the torques; forward dynamics in wheel space (3.29) and in the platform form "
        "(3.48)-(3.50) return the path. Prints the maximum errors and writes one figure.",
    )
    g = groups(p, PATH, INTEGRATION, OUTPUTS)
    g[PATH].add_argument("--alpha", type=float, default=ALPHA_SECTION5, metavar="RAD",
                         help="path angle [rad]")
    g[PATH].add_argument("--beta", type=float, default=BETA_SECTION5, metavar="RAD",
                         help="platform angle [rad]")
    g[PATH].add_argument("--v-ust", type=float, default=V_UST, metavar="M/S",
                         help="set speed of (4.1) [m/s], > 0")
    g[PATH].add_argument("--c", type=float, default=C_PROFILE, metavar="1/S",
                         help="rate constant of (4.1) [1/s], > 0")
    g[PATH].add_argument("--t-r", type=float, default=T_R, metavar="SECONDS",
                         help="acceleration time of (4.1) [s]")
    g[PATH].add_argument("--t-h", type=float, default=T_H, metavar="SECONDS",
                         help="braking time of (4.1) [s], > t_r")
    g[PATH].add_argument("--duration", type=float, default=DURATION, metavar="SECONDS",
                         help=f"simulated time [s], from one step to {SECTION5_MAX_STEPS:,} steps")
    g[INTEGRATION].add_argument("--dt", type=float, default=1e-3, metavar="SECONDS",
                                help="integrator step [s], > 0")
    g[INTEGRATION].add_argument("--integrator", choices=("rk4", "heun", "euler"), default="rk4",
                                help="integration scheme")
    g[INTEGRATION].add_argument("--precision", choices=("float64", "float32"), default="float64",
                                help="floating-point type of the computation")
    g[INTEGRATION].add_argument("--hold", choices=("function", "zoh", "linear"), default="function",
                                help="torque as a function of time, or sampled at dt and held")
    g[OUTPUTS].add_argument("--out", default="paper_check.png", metavar="FILE",
                            help="figure file (png, pdf, svg, ...: the extension gives the format)")
    add_overwrite(g[OUTPUTS], "an existing --out file")
    p.set_defaults(func=run)


def check_args(args) -> mj.PathSpec:
    """Every option of ``paper`` in its range (``OptionError`` naming the flag); the path spec."""
    from mecanum_jax.internal import check_section5

    spec = mj.PathSpec(args.alpha, args.beta, args.v_ust, args.c, args.t_r, args.t_h, args.duration)
    check_section5(spec, args.dt, lambda field: "--" + field.replace("_", "-"))
    return spec


def run(args) -> int:
    from mecanum_jax.cli._outputs import check_outputs

    spec = check_args(args)
    (out,) = check_outputs([(args.out, "--out")], overwrite=args.overwrite)
    try:
        from ._paper_figure import check_format, paper_figure
    except ImportError:
        paper_figure = None
    else:
        check_format(out, "--out")

    import jax

    if args.precision == "float64":
        jax.config.update("jax_enable_x64", True)  # the CLI is an application; the library never does this
    import jax.numpy as jnp

    dtype = jnp.float64 if args.precision == "float64" else jnp.float32
    p = mj.ModelParams.paper()
    hold = None if args.hold == "function" else args.hold
    res = mj.section5_check(p, spec, args.dt, args.integrator, dtype, hold=hold)
    rest = mj.section5_check(p, spec, args.dt, args.integrator, dtype, from_rest=True, hold=hold)
    bad = [f"{form} ({label})" for label, r in (("set state", res), ("from rest", rest))
           for form, e in r.errors.items() if not all(map(math.isfinite, e.values()))]
    if bad:
        raise mj.DataError(f"the check diverged (non-finite errors in {', '.join(bad)}): the step --dt "
                        f"{args.dt:g} s is too large for this path, or its constants overflow {args.precision}")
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
    v0 = float(mj.speed_profile(0.0, spec.v_ust, spec.c, spec.t_r, spec.t_h))
    print(f"the paper reports errors of order 1e-5 m; profile (4.1) at t=0: {v0:.2e} m/s")
    if paper_figure is None:
        print("matplotlib not installed: no figure (pip install 'mecanum-jax[plot]')")
        return 0
    paper_figure(res, p, out)
    print(f"figure: {out}")
    return 0

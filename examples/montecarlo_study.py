"""A Monte Carlo study in a few lines: how far off do robots with 10%-wrong parameters end up?

Robots whose A, B, C and friction arm f are drawn around the paper's values track the Section 5
line with a computed-torque controller (3.28) that knows only the nominal model. Compare the
closed loop with the open-loop feed-forward torques. Usage::

    python examples/montecarlo_study.py [N_ROBOTS] [OUT_DIR]
"""

import sys

import jax.numpy as jnp

import mecanum_jax as mj
from mecanum_jax import montecarlo as mc

n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
out = sys.argv[2] if len(sys.argv) > 2 else None
sampler = mc.parse_spread("A=10%,B=10%,C=10%,f=30%", mj.ModelParams.paper())
for feedback in (True, False):
    controller = mc.ComputedTorque(None, mc.Line(), feedback=feedback)  # None: the nominal model
    res = mc.run_study(n, sampler, duration=10.0, dt=1e-3, controller=controller, dtype=jnp.float32,
                       chunk_size=1000, out=None if out is None else f"{out}/fb{int(feedback)}")
    q50, err = res.summary["final_position_error"]["q50"]
    q95, _ = res.summary["final_position_error"]["q95"]
    label = "closed loop" if feedback else "open loop  "
    print(f"{label}: final position error median {q50:.3e} m (+- {err:.1e}), 95% {q95:.3e} m, "
          f"status {res.summary['status_counts']}")

"""Linearisation about a trajectory: A_k = d step / d state, B_k = d step / d tau (jax.jacfwd),
the starting point of LQR or MPC.

Run: python examples/linearise.py
"""

import jax
import jax.flatten_util
import jax.numpy as jnp

import mecanum_jax as mj

jax.config.update("jax_enable_x64", True)

P = mj.ModelParams.paper()
DT = 1e-2


def discrete_step(x_flat, tau, unravel):
    """x_{k+1} = F(x_k, tau_k): one RK4 step of the rolling model, on a flat state vector."""
    return jax.flatten_util.ravel_pytree(
        mj.step(P, unravel(x_flat), 0.0, DT, tau, model="rolling")
    )[0]


def linearise_along(traj: mj.Trajectory):
    """(A_k, B_k) at each saved instant of a trajectory."""
    x0, unravel = jax.flatten_util.ravel_pytree(traj.final_state())

    def one(phi, dphi, x, y, beta, tau):
        xf = jax.flatten_util.ravel_pytree(mj.State(phi, dphi, x, y, beta))[0]
        return jax.jacfwd(discrete_step, argnums=(0, 1))(xf, tau, unravel)

    return jax.vmap(one)(traj.phi, traj.dphi, traj.x_S, traj.y_S, traj.beta, traj.tau)


if __name__ == "__main__":
    s0 = mj.State.from_body(P, jnp.array([0.3, 0.0, 0.5]))
    traj = mj.simulate(P, s0, mj.multisine(jax.random.key(0)), DT, 100, model="rolling")
    A, B = linearise_along(traj)
    print("A_k:", A.shape, "B_k:", B.shape)
    # the linearisation predicts a small perturbation of one step
    k, dx = 50, 1e-6 * jnp.ones(A.shape[-1])
    x_k, unravel = jax.flatten_util.ravel_pytree(
        mj.State(traj.phi[k], traj.dphi[k], traj.x_S[k], traj.y_S[k], traj.beta[k]))
    exact = discrete_step(x_k + dx, traj.tau[k], unravel) - discrete_step(x_k, traj.tau[k], unravel)
    print("linear prediction error:", float(jnp.max(jnp.abs(A[k] @ dx - exact))))

"""Array shapes of the public signatures (jaxtyping; annotations only, not checked at run time).

Wheel quantities carry the wheel index on the leading axis and broadcast over trailing batch
axes (the structure-of-arrays layout); under ``vmap`` each robot sees the unbatched shapes.
"""

from jaxtyping import Array, Float

Scalar = Float[Array, "*batch"]
"""A scalar per robot: shape ``()``, or the trailing batch axes of a batched call."""
Wheels = Float[Array, "4 *batch"]  # dphi, ddphi, tau, Q: 1 FL, 2 FR, 3 RL, 4 RR
"""One value per wheel (``phi``, ``dphi``, ``ddphi``, ``tau``, ``Q``) on the leading axis, in the order
1 FL, 2 FR, 3 RL, 4 RR: shape ``(4,)``, or ``(4, *batch)``."""
Body = Float[Array, "3 *batch"]  # [v_Sxp, v_Syp, dbeta] or world [dx_S, dy_S, dbeta]
"""A platform velocity: ``[v_Sxp, v_Syp, dbeta]`` in the body frame [m/s, m/s, rad/s] (or ``[dx_S, dy_S,
dbeta]`` in the world frame): shape ``(3,)``, or ``(3, *batch)``."""
Matrix4 = Float[Array, "4 4 *batch"]
"""A wheel-space matrix (the mass matrix M of (3.27), its inverse): shape ``(4, 4)``, or ``(4, 4, *batch)``."""

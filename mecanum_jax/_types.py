"""Array shapes of the public signatures (jaxtyping; annotations only, not checked at run time).

Wheel quantities carry the wheel index on the leading axis and broadcast over trailing batch
axes (the structure-of-arrays layout); under ``vmap`` each robot sees the unbatched shapes.
"""

from jaxtyping import Array, Float

Scalar = Float[Array, "*batch"]
Wheels = Float[Array, "4 *batch"]  # dphi, ddphi, tau, Q: 1 FL, 2 FR, 3 RL, 4 RR
Body = Float[Array, "3 *batch"]  # [v_Sxp, v_Syp, dbeta] or world [dx_S, dy_S, dbeta]
Matrix4 = Float[Array, "4 4 *batch"]

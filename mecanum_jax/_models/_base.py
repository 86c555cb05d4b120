"""The interface of a dynamics model: what the dynamics functions, ``simulate`` and the
regressor ask of one.

No JAX at import (the command line names the models for ``--help``).
"""

from __future__ import annotations

import abc

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:
    from .._friction import Smoothing
    from .._params import ModelParams
    from .._types import Body, Scalar, Wheels


class Model(abc.ABC):
    """A dynamics model of the four-wheeled mecanum robot.

    One subclass per model, one instance of each in [`MODELS`][mecanum_jax.MODELS]. The
    package's functions (``forward_dynamics``, ``simulate``, ``regressor``, ...) take a model by
    its name or as this object, and call its methods while tracing (in Python): the compiled
    program is that of the model's own equations. Instances of one class are equal, so
    they share compiled programs.

    Attributes:
        name: the model's key in ``MODELS`` and its name on the command line.
        n_dof: degrees of freedom of the wheel rates: 4 where every ``dphi`` is a state
            of the model, 3 where the rates lie in the range of J (2.11).
        coriolis: whether the platform equations carry the Coriolis terms ``m_pc w v`` (then
            translation mixed with rotation separates A from C).
        corrected_by: the name of the model that adds what this one is known to lack, or
            None.

    Example:
        >>> import mecanum_jax as mj
        >>> m = mj.MODELS["rolling"]
        >>> m.name, m.n_dof
        ('rolling', 3)
        >>> mj.model_of("rolling") is m
        True
    """

    name: str
    n_dof: int
    coriolis: bool
    corrected_by: str | None = None

    def __init__(self) -> None:  # no arguments (the signature the API reference shows)
        """A model has no arguments: its equations are its class's methods."""
        super().__init__()

    @abc.abstractmethod
    def forward_dynamics(self, p: ModelParams, dphi: Wheels, tau: Wheels,
                         smoothing: Smoothing = "paper") -> Wheels:
        """Wheel accelerations from wheel rates and torques.

        Args:
            p: lumped parameters and geometry (``ModelParams``).
            dphi: wheel rates [rad/s], leading axis 4 (1 FL, 2 FR, 3 RL, 4 RR).
            tau: wheel torques [N m], leading axis 4.
            smoothing: approximation of sgn in the friction (``friction_torque``).

        Returns:
            ddphi [rad/s^2], leading axis 4.
        """

    @abc.abstractmethod
    def inverse_dynamics(self, p: ModelParams, dphi: Wheels, ddphi: Wheels,
                         smoothing: Smoothing = "paper") -> Wheels:
        """Wheel torques that produce ``ddphi`` at rates ``dphi``.

        Args:
            p: lumped parameters and geometry (``ModelParams``).
            dphi: wheel rates [rad/s], leading axis 4.
            ddphi: wheel accelerations [rad/s^2], leading axis 4.
            smoothing: approximation of sgn in the friction (``friction_torque``).

        Returns:
            The wheel torques tau [N m], leading axis 4.
        """

    @abc.abstractmethod
    def body_acceleration(self, p: ModelParams, v_body: Body, Q: Wheels) -> Body:
        """Body-frame acceleration ``d/dt [v_x, v_y, w]`` from generalised forces Q.

        Args:
            p: lumped parameters and geometry (``ModelParams``).
            v_body: body velocity ``[v_x, v_y, w]`` [m/s, m/s, rad/s].
            Q: generalised wheel forces, torque minus friction ``tau - N f sgn(dphi)`` [N m], (4,).

        Returns:
            ``[dv_x, dv_y, dw]`` [m/s^2, m/s^2, rad/s^2].
        """

    @abc.abstractmethod
    def kinetic_energy(self, p: ModelParams, dphi: Wheels) -> Scalar:
        """Kinetic energy [J] at wheel rates ``dphi`` [rad/s], (4,)."""

    @abc.abstractmethod
    def regressor(self, p: ModelParams, dphi: Wheels, ddphi: Wheels, smoothing: Smoothing = "paper"):
        """Regressor Y and selection S with ``Y @ theta == S @ inverse_dynamics(...)``.

        Args:
            p: only the geometry (R, r, sx, sy) is used.
            dphi: wheel rates [rad/s], (4,).
            ddphi: wheel accelerations [rad/s^2], (4,).
            smoothing: approximation of sgn used in the friction column.

        Returns:
            ``(Y, S)``: Y of shape (n_eq, 4), columns for theta = (A, B, C, N f); S of shape
            (n_eq, 4), applied to the measured torques.
        """

    @abc.abstractmethod
    def project_rates(self, p: ModelParams, dphi: Wheels) -> Wheels:
        """The wheel rates of the model nearest ``dphi``: where a run starts from ``dphi``.

        ``simulate`` and the batched rollouts start from these rates; a time loop of the
        model's rates should too.

        Args:
            p: lumped parameters and geometry (``ModelParams``).
            dphi: wheel rates [rad/s], leading axis 4.

        Returns:
            The projected rates [rad/s], the shape of ``dphi``.
        """

    @abc.abstractmethod
    def state_coordinates(self, dphi):
        """The model's ``n_dof`` state coordinates of wheel rates, on the last axis.

        Args:
            dphi: wheel rates [rad/s], last axis 4 (NumPy or JAX).

        Returns:
            The coordinates [rad/s], last axis ``n_dof``, of the array type of ``dphi``.
        """

    @abc.abstractmethod
    def rates_of_state(self, x):
        """Wheel rates from the model's state coordinates (the inverse of
        ``state_coordinates`` on the model's admissible rates).

        Args:
            x: state coordinates [rad/s], last axis ``n_dof``.

        Returns:
            Wheel rates [rad/s], last axis 4.
        """

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self)

    def __hash__(self) -> int:
        return hash(type(self))

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

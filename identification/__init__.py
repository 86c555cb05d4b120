"""identification: fit the mecanum-robot dynamics parameters A, B, C and f to logs.

``fit(logs, FitOptions(...), ...) -> FitResult`` runs a closed-form weighted least-squares initial estimate, a
multiple-shooting simulation-error refinement (Levenberg-Marquardt with the exact forward-mode
Jacobian, or optax L-BFGS/Adam), Gauss-Newton covariance corrected for correlated residuals,
and an identifiability verdict from the Fisher information in the modal basis of M
(whose eigenvectors do not depend on A, B, C, (3.27)). The CLI is ``mecanum-jax identify``
(``mecanum_jax.cli._identify``). ``FitResult.validate(held_out)`` simulates the fit on logs it
has not seen (``ValidationResult``; ``identify --validate``).

Experiment design (``identification.design``): ``design_excitation(nominal, DesignOptions(...),
Limits(...)) -> ExcitationPlan``, the reference motion that makes the fit's targets most precise
within the robot's limits (CLI ``mecanum-jax excite``).

This package imports optax (lazily, inside the optax path) but not mcap.
"""

from ._data import noise_std as noise_std
from ._data import savgol as savgol
from ._fit import choose_model as choose_model
from ._fit import fit as fit
from ._options import FitOptions as FitOptions
from ._regression import RegressionResult as RegressionResult
from ._regression import regression as regression
from ._result import Estimate as Estimate
from ._result import FitMetrics as FitMetrics
from ._result import FitResult as FitResult
from ._synthetic import SensorNoise as SensorNoise
from ._synthetic import log_from_trajectory as log_from_trajectory
from ._synthetic import synthetic_log as synthetic_log
from ._held_out import check_held_out as check_held_out
from ._validation import HorizonValidation as HorizonValidation
from ._validation import ValidationResult as ValidationResult
from .calibration import CalibrationResult as CalibrationResult
from .calibration import calibrate as calibrate
from .calibration import calibration_log as calibration_log
from .design import DesignOptions as DesignOptions
from .design import ExcitationPlan as ExcitationPlan
from .design import Limits as Limits
from .design import design_excitation as design_excitation

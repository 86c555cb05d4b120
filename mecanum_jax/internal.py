"""What the sister packages (``logs``, ``montecarlo``, ``cli``, ``identification``) use of the core.

**Unstable**: nothing here is public API. Names may change or go in any release without a
deprecation period; import them only from this project's own packages (as diffrax imports
``equinox.internal``). A user who needs one of them should ask for it to be made public.

The rule this module serves (README, "Layout"; enforced by ``tests/test_layout.py``): no package
imports another package's underscore modules.

Lazy like the package itself (``mecanum_jax/_lazy.py``): a name imports its module on first
use, so the log reader's checks and the CLI's error handling need no JAX.
"""

from ._lazy import attach as _attach

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy, pyright read it so)
if TYPE_CHECKING:
    from ._checks import check_choice as check_choice
    from ._checks import check_finite as check_finite
    from ._checks import check_int as check_int
    from ._checks import check_positive as check_positive
    from ._checks import check_range as check_range
    from ._checks import check_shape as check_shape
    from ._checks import is_traced as is_traced
    from ._dynamics import platform_rates as platform_rates
    from ._errors import LogError as LogError
    from ._errors import one_line as one_line
    from ._friction import FRICTION_TERMS as FRICTION_TERMS
    from ._friction import PAPER_SHARPNESS as PAPER_SHARPNESS
    from ._friction import FrictionTerm as FrictionTerm
    from ._friction import split_smoothing as split_smoothing
    from ._io import atomic_write as atomic_write
    from ._io import check_output as check_output
    from ._io import write_bytes as write_bytes
    from ._io import write_text as write_text
    from ._kinematics import E as E
    from ._kinematics import from_modal as from_modal
    from ._kinematics import modal as modal
    from ._lazy import attach as lazy_attach
    from ._models import MODELS as MODELS
    from ._models import Model as Model
    from ._models import check_model as check_model
    from ._models import model_of as model_of
    from ._paper_check import check_section5 as check_section5
    from ._params import GEOMETRY as GEOMETRY
    from ._params import half_sum as half_sum
    from ._params import rolling_radius as rolling_radius
    from ._progress import Progress as Progress
    from ._pytree_split import combine as combine
    from ._pytree_split import node_types as node_types
    from ._pytree_split import partition as partition
    from ._result_file import ResultFile as ResultFile
    from ._result_file import read_result_file as read_result_file
    from ._runge_kutta import explicit_step as explicit_step
    from ._section5 import ALPHA_SECTION5 as ALPHA_SECTION5
    from ._section5 import BETA_SECTION5 as BETA_SECTION5
    from ._section5 import C_PROFILE as C_PROFILE
    from ._section5 import DURATION as DURATION
    from ._section5 import MAX_STEPS as SECTION5_MAX_STEPS
    from ._section5 import T_H as T_H
    from ._section5 import T_R as T_R
    from ._section5 import V_UST as V_UST
    from ._simulate import HOLDS as HOLDS
    from ._simulate import INTEGRATORS as INTEGRATORS
    from ._simulate_args import check_options as check_options
    from ._trace_cache import cached_jit as cached_jit
    from ._trace_cache import set_directory as set_trace_directory
    from ._trajectories import distance as distance

del TYPE_CHECKING

_LAZY = {  # public name -> its module (or module:name where the name differs)
    "check_choice": "_checks",
    "check_finite": "_checks",
    "check_int": "_checks",
    "check_positive": "_checks",
    "check_range": "_checks",
    "check_shape": "_checks",
    "is_traced": "_checks",
    "platform_rates": "_dynamics",
    "LogError": "_errors",
    "one_line": "_errors",
    "FRICTION_TERMS": "_friction",
    "FrictionTerm": "_friction",
    "PAPER_SHARPNESS": "_friction",
    "split_smoothing": "_friction",
    "atomic_write": "_io",
    "check_output": "_io",
    "write_bytes": "_io",
    "write_text": "_io",
    "E": "_kinematics",
    "from_modal": "_kinematics",
    "modal": "_kinematics",
    "lazy_attach": "_lazy:attach",
    "MODELS": "_models",
    "Model": "_models",
    "check_model": "_models",
    "model_of": "_models",
    "SECTION5_MAX_STEPS": "_section5:MAX_STEPS",
    "check_section5": "_paper_check",
    "GEOMETRY": "_params",
    "half_sum": "_params",
    "rolling_radius": "_params",
    "Progress": "_progress",
    "ResultFile": "_result_file",
    "read_result_file": "_result_file",
    "HOLDS": "_simulate",
    "INTEGRATORS": "_simulate",
    "combine": "_pytree_split",
    "explicit_step": "_runge_kutta",
    "node_types": "_pytree_split",
    "partition": "_pytree_split",
    "check_options": "_simulate_args",
    "cached_jit": "_trace_cache",
    "set_trace_directory": "_trace_cache:set_directory",
    "ALPHA_SECTION5": "_section5",
    "BETA_SECTION5": "_section5",
    "C_PROFILE": "_section5",
    "DURATION": "_section5",
    "T_H": "_section5",
    "T_R": "_section5",
    "V_UST": "_section5",
    "distance": "_trajectories",
}

__getattr__, __dir__, _ = _attach(__name__, _LAZY)
__all__ = [
    "ALPHA_SECTION5",
    "BETA_SECTION5",
    "C_PROFILE",
    "DURATION",
    "E",
    "FRICTION_TERMS",
    "FrictionTerm",
    "GEOMETRY",
    "HOLDS",
    "INTEGRATORS",
    "LogError",
    "MODELS",
    "Model",
    "PAPER_SHARPNESS",
    "Progress",
    "ResultFile",
    "SECTION5_MAX_STEPS",
    "T_H",
    "T_R",
    "V_UST",
    "atomic_write",
    "cached_jit",
    "check_choice",
    "check_finite",
    "check_int",
    "check_model",
    "check_options",
    "check_output",
    "check_positive",
    "check_range",
    "check_section5",
    "check_shape",
    "combine",
    "distance",
    "explicit_step",
    "from_modal",
    "half_sum",
    "is_traced",
    "lazy_attach",
    "modal",
    "model_of",
    "node_types",
    "one_line",
    "partition",
    "platform_rates",
    "read_result_file",
    "rolling_radius",
    "set_trace_directory",
    "split_smoothing",
    "write_bytes",
    "write_text",
]

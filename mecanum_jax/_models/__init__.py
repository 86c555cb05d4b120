"""The dynamics models of the robot, one class each, and their table by name.

Modules:

* ``_base``: the interface every model implements ([`Model`][mecanum_jax.Model]);
* ``_registry``: the table ``MODELS`` (name -> model) and [`model_of`][mecanum_jax.model_of];
* ``_body``: the body-frame equations (3.48)-(3.50) both models share;
* ``_paper``: the printed model of [HR2017] ([`PaperModel`][mecanum_jax.PaperModel], ``"paper"``);
* ``_rolling``: the corrected rolling-without-slip model ([`RollingModel`][mecanum_jax.RollingModel], ``"rolling"``).

Importing this package imports neither JAX nor NumPy: the command line lists the models' names
for ``--help`` from ``MODELS``, whose entries load their module on first use.
"""

from ._base import Model as Model
from ._registry import MODELS as MODELS
from ._registry import check_model as check_model
from ._registry import model_of as model_of

"""Continuous-time system identification from recorded runs (thesis Sec. 3.7, 3.9, 3.10.3).

Modules, one concern each:

* :mod:`.prbs` — PRBS excitation, crest factor (3.26), excited band;
* :mod:`.preprocess` — equilibrium/mean removal (3.29-3.32), detrending, band-limiting,
  outliers, resampling onto one time base;
* :mod:`.ctfit` — :func:`tfest`: SVF/GPMF least squares (3.39-3.45), SRIVC (3.46-3.47),
  output-error refinement;
* :mod:`.validation` — fit %, S1/S2 (3.51), residual tests (3.52-3.53), Hankel singular
  values and the reduction test (3.49);
* :mod:`.cover` — :func:`uncertainty_cover`, multiplicative weights covering a family;
* :mod:`.acceleration` — the acceleration model family and its weight (Sec. 3.9-3.10.3);
* :mod:`.model_file` — YAML model files, :func:`load_identified_tf`;
* :mod:`.report` — figures (Figs. 3.4-3.6, 3.10-3.12) and a Markdown report.
"""

from .acceleration import AccelerationModel, LoadStep, identify_acceleration_model, segment_load_steps
from .cover import relative_errors, uncertainty_cover
from .ctfit import IdentificationError, IdentifiedTF, NotPersistentlyExcitingError, UnstableModelError, tfest
from .model_file import load_identified_model, load_identified_tf, save_identified_tf
from .prbs import PRBSSignal, crest_factor, prbs
from .validation import fit_and_validate, order_reduction_test, residual_tests, validate

__all__ = [
    "AccelerationModel",
    "IdentificationError",
    "IdentifiedTF",
    "LoadStep",
    "NotPersistentlyExcitingError",
    "PRBSSignal",
    "UnstableModelError",
    "crest_factor",
    "fit_and_validate",
    "identify_acceleration_model",
    "load_identified_model",
    "load_identified_tf",
    "order_reduction_test",
    "prbs",
    "relative_errors",
    "residual_tests",
    "save_identified_tf",
    "segment_load_steps",
    "tfest",
    "uncertainty_cover",
    "validate",
]

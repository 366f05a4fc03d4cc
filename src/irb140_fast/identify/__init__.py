"""Dynamic identification: base parameters, excitation, least squares, from measurements.

Needs scipy (the ``study`` extra). Works on any robot with ``n``, ``regressor(q, qd, qdd)``,
``parameter_vector()``, ``joint_limits``, ``velocity_limits`` and ``effort_limits`` (see
:mod:`.parameters`); ``with_parameters`` is used when present.
"""

from .base import BaseParameters, base_parameters
from .consistency import inconsistent_links, is_physically_consistent, pseudo_inertia
from .excitation import Excitation, FourierSeries, excitation
from .least_squares import Identification, least_squares
from .measurements import condition_number, from_measurements
from .parameters import parameter_names

__all__ = ["BaseParameters", "base_parameters", "Identification", "least_squares",
           "pseudo_inertia", "is_physically_consistent", "inconsistent_links",
           "parameter_names", "excitation", "Excitation", "FourierSeries",
           "from_measurements", "condition_number"]

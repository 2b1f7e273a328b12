"""The analytic model: closures, volume fraction (7), C from (13), velocity (12).

Pure functions on numpy arrays; no dask, xarray, click or files here.
"""

from .closures import (PHI_BAR_FIT, PHI_MAX_FIT, eta_from_material, eta_radicand,
                       matching_point, phi_bar, phi_max, phi_regime)
from .full_velocity import (AnalyticComparison, FullVelocityAsymptotic,
                            compare_with_analytic, full_velocity_asymptotic,
                            ratio_closed_form)
from .phi import phi_asymptotic
from .ratio import (MAX_ROOTS, CSolution, log_ratio_of_c, ratio_limit_small_c, ratio_of_c,
                    solve_c)
from .status import FLAG_MEANINGS, FLAG_VALUES, MESSAGES, Status, is_usable
from .velocity import u_normalized, u_profile, velocity_coefficients

__all__ = [
    "PHI_BAR_FIT", "PHI_MAX_FIT", "eta_from_material", "eta_radicand", "matching_point",
    "phi_bar", "phi_max", "phi_regime", "phi_asymptotic", "FLAG_MEANINGS", "FLAG_VALUES",
    "MESSAGES", "Status", "is_usable",
    "MAX_ROOTS", "CSolution", "log_ratio_of_c", "ratio_limit_small_c", "ratio_of_c", "solve_c",
    "u_normalized", "u_profile", "velocity_coefficients",
    "AnalyticComparison", "FullVelocityAsymptotic", "compare_with_analytic",
    "full_velocity_asymptotic", "ratio_closed_form",
]

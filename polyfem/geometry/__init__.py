"""Geometry processing on polyfem's operators: the Laplacians that have no weak form
(uniform / umbrella, mean value) and the property table of every discretization.

The sign convention is the package's: ``stiffness`` is positive semi-definite and the
Laplacian is L = −M⁻¹K, so L x ≈ Δ x (≈ −2 H n on a surface). :func:`laplacian` returns L
for any operator, also the non-symmetric ones that are not elements.
"""

from polyfem.geometry.laplacians import OPERATOR_NAMES, laplacian, mean_value_laplacian, uniform_laplacian
from polyfem.geometry.properties import PROPERTY_KEYS, operator_properties, property_table

__all__ = ["OPERATOR_NAMES", "PROPERTY_KEYS", "laplacian", "mean_value_laplacian", "operator_properties",
           "property_table", "uniform_laplacian"]

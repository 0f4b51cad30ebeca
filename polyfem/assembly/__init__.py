"""The assembler, in four rooms: :mod:`~polyfem.assembly.operators` (stiffness, mass,
gradient, elasticity, loads), :mod:`~polyfem.assembly.material` (the Lamé law),
:mod:`~polyfem.assembly.probes` (point location) and :mod:`~polyfem.assembly.norms`
(error norms). The public names are the same as when it was one module.

Sign convention: ``stiffness`` is symmetric positive semi-definite, K_ij = ∫ ∇φi·∇φj; the
discrete Laplacian is −M⁻¹K (libigl's cotmatrix is −K).
"""

from polyfem.assembly.material import MATERIAL_KEYS, PLANES, lame_parameters, law_name
from polyfem.assembly.norms import energy_error, field_gradient_rules, gradient_error, mass_norms
from polyfem.assembly.operators import (dof_positions, elasticity, elasticity_by_cell, gradient, load_vector, mass, mass_batches,
                                        mass_product, resolve, stiffness)
from polyfem.assembly.probes import (EXTRAPOLATE_LIMIT, TET10_EDGES, TRI6_EDGES, cell_gradients, point_interpolation,
                                     probe, sample_interpolation, simplex_geometry)

__all__ = ["elasticity_by_cell", "MATERIAL_KEYS", "PLANES", "lame_parameters", "law_name", "energy_error", "field_gradient_rules",
           "gradient_error", "mass_norms", "dof_positions", "elasticity", "gradient", "load_vector", "mass",
           "mass_batches", "mass_product", "resolve", "stiffness", "EXTRAPOLATE_LIMIT", "TET10_EDGES", "TRI6_EDGES",
           "cell_gradients", "point_interpolation", "probe", "sample_interpolation", "simplex_geometry"]

"""Geometry processing on polyfem's operators (any Laplacian: the elements, and the
uniform and mean value weights that have no weak form).

- :func:`laplacian`, :func:`uniform_laplacian`, :func:`mean_value_laplacian`;
- :func:`operator_properties`, :func:`property_table`: SYM, LOC, LIN, POS, PSD measured;
- :func:`mean_curvature`, :func:`mean_curvature_normal`, :func:`gaussian_curvature`;
- :func:`smooth`: implicit fairing and mean-curvature flow;
- :func:`heat_geodesics`, :class:`HeatGeodesics`: the heat method;
- :func:`exact_geodesics`: exact polyhedral distance (MMP, the reference);
  :class:`PointCloudGeodesics`: the heat method on point clouds;
- :class:`VectorHeat`, :func:`transport_vector`, :func:`log_map`: the vector heat method
  (parallel transport, logarithmic map) on triangle and polygon meshes;
- :func:`parameterize`, :func:`fold_overs`: harmonic (Tutte, Floater, cotan) maps of disks;
- :func:`lscm`, :func:`spectral_conformal`, :func:`conformal_energy`, :func:`distortion`:
  free-boundary conformal maps with any element, and their angle and area distortion;
- :func:`principal_curvatures`: κ1, κ2 and their directions;
- :func:`boundary_loops`, :func:`fill_holes`, :func:`disk_patch`, :func:`geodesic_disk`,
  :func:`submesh`: disks cut out of surfaces (a geodesic ball, a scan with its holes filled);
- :func:`eigenfunctions`, :func:`heat_kernel_signature`: manifold harmonics;
- :class:`LaplacianEditor`: Laplacian editing, optionally as-rigid-as-possible;
- :func:`k_harmonic`, :func:`k_harmonic_deformation`: harmonic, biharmonic, ... interpolation.

The sign convention is the package's: ``stiffness`` is positive semi-definite and the
Laplacian is L = −M⁻¹K, so L x ≈ Δx = −2 H n on a surface.
"""

from polyfem.geometry.exact_geodesics import exact_geodesics  # (the submodule's name: bound eagerly)
from polyfem.lazy import lazy_names

# each name loads with its submodule when first used (start-up time)
__getattr__, __dir__ = lazy_names(__name__, {
    "curvature": ["gaussian_curvature", "mean_curvature", "mean_curvature_normal", "principal_curvatures", "tangent_frames", "vertex_normals"],
    "deformation": ["k_harmonic", "k_harmonic_deformation", "k_harmonic_operator"],
    "editing": ["LaplacianEditor"],
    "geodesics": ["HeatGeodesics", "heat_geodesics"],
    "laplacians": ["OPERATOR_NAMES", "laplacian", "mean_value_laplacian", "uniform_laplacian"],
    "parameterization": ["boundary_loop", "conformal_energy", "distortion", "fold_overs", "lscm", "parameterize", "spectral_conformal"],
    "point_cloud": ["PointCloudGeodesics", "point_cloud_geodesics", "tangent_gradient"],
    "patches": ["boundary_loops", "disk_patch", "face_components", "fill_holes", "geodesic_disk", "submesh"],
    "properties": ["PROPERTY_KEYS", "convergence_rate", "operator_properties", "property_table"],
    "smoothing": ["smooth"],
    "spectral": ["eigenfunctions", "heat_kernel_signature"],
    "vector_heat": ["VectorHeat", "log_map", "transport_vector"],
})

__all__ = [
    "OPERATOR_NAMES", "PROPERTY_KEYS", "HeatGeodesics", "LaplacianEditor", "boundary_loop", "boundary_loops",
    "convergence_rate", "disk_patch", "eigenfunctions", "face_components", "fill_holes", "fold_overs", "geodesic_disk",
    "submesh", "gaussian_curvature", "heat_geodesics", "heat_kernel_signature", "laplacian",
    "mean_curvature", "mean_curvature_normal", "principal_curvatures", "tangent_frames", "mean_value_laplacian", "operator_properties", "parameterize",
    "property_table", "smooth", "exact_geodesics", "PointCloudGeodesics", "point_cloud_geodesics", "tangent_gradient",
    "VectorHeat", "log_map", "transport_vector", "k_harmonic", "k_harmonic_deformation", "k_harmonic_operator", "conformal_energy", "distortion", "lscm", "spectral_conformal", "uniform_laplacian", "vertex_normals",
]

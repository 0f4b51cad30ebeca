"""Mesh generators for the benchmark families (deterministic by seed, any level).

One module per domain: :mod:`~polyfem.mesh.generate.square` (unit square),
:mod:`~polyfem.mesh.generate.sphere` (unit sphere, torus), :mod:`~polyfem.mesh.generate.cube`
(unit cube), :mod:`~polyfem.mesh.generate.ball` (unit ball), and
:mod:`~polyfem.mesh.generate.tetrahedralize` (any closed triangle surface -> tetrahedra,
fTetWild) and :mod:`~polyfem.mesh.generate.polyhedral` (-> polyhedra: the dual of those
tetrahedra, cut at the surface). :func:`generate` maps a family name (:data:`FAMILIES`, one :class:`Family`
record each) and a refinement level to a mesh; each level halves the mesh size.
:func:`perturb` moves interior vertices (non-planar faces).
"""

from polyfem.lazy import lazy_names
from polyfem.mesh.generate.tetrahedralize import tetrahedralize  # (the submodule's name: bound eagerly)

# each name loads with its submodule when first used (start-up time)
__getattr__, __dir__ = lazy_names(__name__, {
    "ball": ["hex_ball", "tet_ball"],
    "common": ["perturb"],
    "cube": ["hex_cube", "mixed_cube", "prism_cube", "pyramid_cube", "tet_cube", "truncated_cube", "truncated_octahedra_cube", "voronoi_cube"],
    "families": ["FAMILIES", "OPTIONS", "Family", "Option", "family", "generate"],
    "sphere": ["concave_sphere", "hex_sphere", "quad_sphere", "torus_surface", "triangle_sphere", "voronoi_sphere"],
    "square": ["concave_square", "irregular_triangle_square", "quad_square", "triangle_square", "voronoi_square"],
    "polyhedral": ["polyhedral_mesh", "tet_dual", "voronoi_polyhedra"],
})

__all__ = [
    "FAMILIES", "OPTIONS", "Family", "Option", "family", "generate", "perturb", "tetrahedralize", "polyhedral_mesh", "tet_dual", "voronoi_polyhedra",
    "triangle_square", "irregular_triangle_square", "quad_square", "concave_square", "voronoi_square",
    "triangle_sphere", "quad_sphere", "concave_sphere", "hex_sphere", "voronoi_sphere", "torus_surface",
    "tet_cube", "hex_cube", "pyramid_cube", "prism_cube", "truncated_cube", "truncated_octahedra_cube", "voronoi_cube",
    "mixed_cube", "hex_ball", "tet_ball",
]

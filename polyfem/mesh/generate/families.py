"""The generated mesh families: one :class:`Family` record per family, from which
:func:`generate`, the YAML schema's ``mesh.generate`` options, its "did you mean" hints and
the README's family table are all derived.

Every level halves the mesh size: 4x the cells in 2D, 8x in 3D (``size: subdivisions``:
twice the subdivisions per side; ``size: cells``: 4^l or 8^l times the cells; ``size:
level``: one more subdivision level of a recursive construction).
"""

from __future__ import annotations

import math

import numpy as np
from dataclasses import dataclass, field
from typing import Callable, Literal

from polyfem.errors import MeshError
from polyfem.mesh.generate.ball import hex_ball, tet_ball
from polyfem.mesh.generate.common import perturb
from polyfem.mesh.generate.domain import (bilinear, box_extent, check_domain, contains, jitter_box, map_points, tile,
                                          tile_counts)
from polyfem.mesh.generate.cube import (hex_cube, mixed_cube, prism_cube, pyramid_cube, tet_cube, truncated_cube,
                                        truncated_octahedra_cube, voronoi_cube)
from polyfem.mesh.generate.sphere import concave_sphere, hex_sphere, quad_sphere, torus_surface, triangle_sphere, voronoi_sphere
from polyfem.mesh.generate.square import (concave_square, irregular_triangle_square, quad_square, triangle_square,
                                          voronoi_square)
from polyfem.mesh.mesh import Mesh
from polyfem.suggest import hint


@dataclass(frozen=True)
class Option:
    """A family option: its type, bounds (pydantic ``Field`` keywords) and a line of help."""

    name: str
    kind: type
    doc: str
    bounds: dict = field(default_factory=dict)


OPTIONS = {o.name: o for o in (
    Option("jitter", float, "move interior vertices by up to this fraction of h per coordinate", {"ge": 0, "lt": 0.5}),
    Option("depth", float, "depth of the chevron notch (fraction of h)", {"ge": 0, "lt": 1}),
    Option("lloyd", int, "Lloyd relaxation steps of the Voronoi seeds", {"ge": 0, "le": 1000}),
    Option("cap", float, "keep the faces with z > cap (a spherical cap with a boundary)", {"gt": -1, "lt": 1}),
    Option("core", float, "relative size of the inner cube of the ball", {"gt": 0, "lt": 1}),
    Option("pattern", Literal["union_jack", "diagonal", "crossed"],
           "how grid squares are split: union_jack (alternating diagonals, the default), diagonal (all one "
           "way: shows P1 locking), crossed (four triangles about the centre)"),
    Option("perturb", float, "move interior vertices randomly by up to this fraction of their shortest edge "
                             "per coordinate (non-planar faces; every family)", {"ge": 0, "lt": 0.5}),
)}


@dataclass(frozen=True)
class Family:
    """A generated mesh family.

    ``build(size, seed, **options)`` makes the mesh of a given size, where the size is the
    subdivisions per side (``size == "subdivisions"``), the number of cells (``"cells"``)
    or a recursion level (``"level"``); ``first(cells, n)`` gives the size of level 0 from
    the case's ``cells`` / ``n`` (None when not given).
    """

    name: str
    domain: str
    kind: str
    summary: str
    build: Callable[..., Mesh]
    size: str
    first: Callable[[int | None, int | None], int]
    options: tuple[str, ...] = ()
    seeded: bool = False
    #: ``build`` accepts ``extent=`` (side ratios) and meshes that box directly; the other
    #: square and cube families are tiled onto a box (:mod:`polyfem.mesh.generate.domain`)
    extent: bool = False
    #: the unit-square (cube) mesh repeats across opposite sides, so it can be tiled
    tileable: bool = True

    def size_at(self, level: int, cells: int | None = None, n: int | None = None) -> int:
        s0 = self.first(cells, n)
        if self.size == "subdivisions":
            return int(s0) * 2**level
        if self.size == "cells":
            return int(s0) * (8 if self.kind == "volume" else 4) ** level
        return int(s0) + level

    def estimate(self, level: int = 0, cells: int | None = None, n: int | None = None, domain=None,
                 **options) -> tuple[float, float]:
        """(cells, vertices) of the mesh at ``level``, estimated from the family's counts
        (:data:`COUNTS`) without building it: within a factor of about 2, for guards on size
        (a float, so that absurd sizes do not overflow)."""
        per, verts = COUNTS[self.name]
        s0 = float(self.first(cells, n))
        d = 3 if self.kind == "volume" else 2
        if self.size == "subdivisions":
            if self.name == "mixed":
                s0 = max(3.0, s0)
            if options.get("pattern") == "crossed":
                per *= 2
            c = per * (s0 * 2.0**level) ** d
        elif self.size == "cells":
            c = s0 * float(2**d) ** level
        else:
            c = per * 4.0 ** (s0 + level)
        if isinstance(domain, dict) and domain.get("box") is not None:
            try:
                c *= float(np.prod(box_extent(np.asarray(domain["box"], dtype=float))))
            except (MeshError, ValueError, TypeError):
                pass
        return c, c * verts

    def mesh(self, level: int = 0, cells: int | None = None, n: int | None = None, seed: int = 0, domain=None,
             **options) -> Mesh:
        """The mesh at ``level``; ``options`` among :attr:`options` (and ``perturb``);
        ``domain`` {box: [lo, hi]} or {quad: [p0, p1, p2, p3]} maps it (see
        :mod:`polyfem.mesh.generate.domain`)."""
        unknown = [k for k in options if k not in self.options and k != "perturb"]
        if unknown:
            raise MeshError(f"mesh family {self.name!r} has no option {unknown[0]!r}"
                            f" (its options: {', '.join(self.options + ('perturb',))})")
        if level < 0:
            raise MeshError(f"level must be >= 0, got {level}")
        amount = options.pop("perturb", 0.0) or 0.0
        size = self.size_at(level, cells, n)
        if domain is None or isinstance(domain, str):
            if isinstance(domain, str) and domain != self.domain:
                raise MeshError(f"mesh.domain: family {self.name!r} meshes the {self.domain}, not {domain!r}")
            mesh = self.build(size, seed, **options)
        else:
            mesh = self._mapped(size, seed, domain, options)
        return perturb(mesh, amount, seed) if amount else mesh

    def check_domain(self, domain):
        """``(kind, points)`` of a box or quad domain for this family, or a MeshError."""
        if self.domain not in ("unit_square", "unit_cube"):
            raise MeshError(f"mesh.domain: family {self.name!r} meshes the {self.domain.replace('_', ' ')}; box and "
                            "quad domains apply to the square and cube families")
        kind, pts = check_domain(domain, 2 if self.domain == "unit_square" else 3, self.name)
        if kind == "box" and not self.extent and not self.tileable:
            raise MeshError(f"mesh.domain.box: family {self.name!r} does not repeat across the sides of its cube, so "
                            "it cannot be tiled onto a box (use a unit-cube domain or another family)")
        return kind, pts

    def contains(self, x: np.ndarray, domain=None, tol: float = 1e-9) -> bool:
        """Whether the point x lies in this family's domain, or in a box or quad ``domain``."""
        if domain is not None:
            return contains(domain, x, tol)
        if self.domain == "unit_ball":
            return float(np.linalg.norm(x)) <= 1 + tol
        return bool(np.all(x >= -tol) and np.all(x <= 1 + tol))

    def _mapped(self, size, seed, domain, options) -> Mesh:
        kind, pts = self.check_domain(domain)
        if kind == "quad":
            mesh = self.build(size, seed, **options)
            return map_points(mesh, bilinear(mesh.points, pts))
        ext = box_extent(pts)
        if self.extent:
            if self.size == "cells":  # cells of a square (cube) of the shortest side
                size = max(2, round(size * float(np.prod(ext))))
            mesh = self.build(size, seed, extent=ext, **options)
            span = ext
        else:
            jitter = options.pop("jitter", 0.0) or 0.0
            span = tile_counts(ext)
            mesh = jitter_box(tile(self.build(size, seed, **options), span), span, 1.0 / size, jitter, seed)
        return map_points(mesh, pts[0] + mesh.points * ((pts[1] - pts[0]) / span))


def _subdivisions(per_cell: Callable[[float], float], default_cells: int):
    """Level-0 subdivisions: ``n``, else from ``cells`` (default ``default_cells``)."""
    return lambda cells, n: n if n is not None else max(1, round(per_cell(cells if cells is not None else default_cells)))


def _sphere_level(base: int, cells_at_base: int, divisor: int):
    return lambda cells, n: base if cells is None else max(0, round(math.log(max(cells, cells_at_base) / divisor, 4)))


_FAMILIES = [
    Family("triangles", "unit_square", "planar", "structured right triangles",
           lambda n, seed, **o: triangle_square(n, seed=seed, **o), "subdivisions", _subdivisions(lambda c: math.sqrt(c / 2), 16),
           ("jitter", "pattern"), True, True),
    Family("irregular_triangles", "unit_square", "planar", "Delaunay triangles of jittered points",
           lambda n, seed, **o: irregular_triangle_square(n, seed=seed, **o), "subdivisions",
           _subdivisions(lambda c: math.sqrt(c / 2), 16), (), True, True),
    Family("quads", "unit_square", "planar", "structured quadrilaterals",
           lambda n, seed, **o: quad_square(n, seed=seed, **o), "subdivisions", _subdivisions(math.sqrt, 16), ("jitter",), True,
           True),
    Family("concave", "unit_square", "planar", "non-convex chevron polygons",
           lambda n, seed, **o: concave_square(n, **o), "subdivisions", _subdivisions(math.sqrt, 16), ("depth",)),
    Family("voronoi", "unit_square", "planar", "Lloyd-relaxed Voronoi polygons, clipped",
           lambda c, seed, **o: voronoi_square(c, seed=seed, **o), "cells",
           lambda cells, n: cells if cells is not None else (n * n if n else 16), ("lloyd",), True, True),
    Family("sphere_triangles", "unit_sphere", "surface", "subdivided icosahedron (closed, or a cap)",
           lambda lv, seed, **o: triangle_sphere(lv, **o), "level", _sphere_level(0, 20, 20), ("cap",)),
    Family("sphere_quads", "unit_sphere", "surface", "cube-sphere quadrilaterals",
           lambda n, seed, **o: quad_sphere(n), "subdivisions", _subdivisions(lambda c: math.sqrt(c / 6), 16)),
    Family("sphere_concave", "unit_sphere", "surface", "cube-sphere chevrons (non-convex, non-planar)",
           lambda n, seed, **o: concave_sphere(n, **o), "subdivisions", _subdivisions(lambda c: math.sqrt(c / 6), 16), ("depth",)),
    Family("sphere_hexagons", "unit_sphere", "surface", "Goldberg polyhedra (hexagons and 12 pentagons)",
           lambda lv, seed, **o: hex_sphere(lv), "level", _sphere_level(1, 12, 10)),
    Family("sphere_voronoi", "unit_sphere", "surface", "spherical Voronoi cells",
           lambda c, seed, **o: voronoi_sphere(c, seed=seed, **o), "cells",
           lambda cells, n: cells if cells is not None else 64, ("lloyd",), True),
    Family("torus", "torus", "surface", "a closed triangle surface (for tetrahedralize)",
           lambda n, seed, **o: torus_surface(n), "subdivisions", _subdivisions(lambda c: max(3.0, math.sqrt(c / 6)), 16)),
    Family("tets", "unit_cube", "volume", "Kuhn tetrahedra of a hexahedral grid",
           lambda n, seed, **o: tet_cube(n, seed=seed, **o), "subdivisions", _subdivisions(lambda c: (c / 6) ** (1 / 3), 8),
           ("jitter",), True),
    Family("hexes", "unit_cube", "volume", "hexahedra",
           lambda n, seed, **o: hex_cube(n, seed=seed, **o), "subdivisions", _subdivisions(lambda c: c ** (1 / 3), 8),
           ("jitter",), True),
    Family("pyramids", "unit_cube", "volume", "six pyramids per grid cube",
           lambda n, seed, **o: pyramid_cube(n, seed=seed, **o), "subdivisions", _subdivisions(lambda c: (c / 6) ** (1 / 3), 8),
           ("jitter",), True),
    Family("prisms", "unit_cube", "volume", "two triangular prisms per grid cube",
           lambda n, seed, **o: prism_cube(n, seed=seed, **o), "subdivisions", _subdivisions(lambda c: (c / 2) ** (1 / 3), 8),
           ("jitter",), True),
    Family("truncated", "unit_cube", "volume", "cuboctahedra and corner tetrahedra (the course's family)",
           lambda n, seed, **o: truncated_cube(n, seed=seed, **o), "subdivisions", _subdivisions(lambda c: (c / 9) ** (1 / 3), 8),
           ("jitter",), True),
    Family("truncated_octahedra", "unit_cube", "volume", "body-centred cubic Voronoi cells, clipped",
           lambda n, seed, **o: truncated_octahedra_cube(n), "subdivisions",
           _subdivisions(lambda c: max(1.0, (c / 2) ** (1 / 3)), 8)),
    Family("voronoi_cube", "unit_cube", "volume", "clipped Voronoi polyhedra",
           lambda c, seed, **o: voronoi_cube(c, seed=seed, **o), "cells",
           lambda cells, n: cells if cells is not None else (n**3 if n else 27), ("lloyd",), True, True),
    Family("mixed", "unit_cube", "volume", "tetrahedra, hexahedra, pyramids and polyhedra, conforming",
           lambda n, seed, **o: mixed_cube(max(3, n)), "subdivisions", _subdivisions(lambda c: max(3.0, c ** (1 / 3)), 8),
           tileable=False),
    Family("ball_hexes", "unit_ball", "volume", "cube-sphere hexahedra",
           lambda n, seed, **o: hex_ball(n, **o), "subdivisions", _subdivisions(lambda c: (c / 8) ** (1 / 3), 8), ("core",)),
    Family("ball_tets", "unit_ball", "volume", "Kuhn tetrahedra mapped to the ball",
           lambda n, seed, **o: tet_ball(n, **o), "subdivisions", _subdivisions(lambda c: (c / 48) ** (1 / 3), 8), ("core",)),
]
FAMILIES: dict[str, Family] = {f.name: f for f in _FAMILIES}

#: (cells per size unit, vertices per cell) of each family, for :meth:`Family.estimate`: cells =
#: factor · s^d for subdivisions s, factor · 4^level for recursive families, the size itself
#: for cell counts; vertices per cell on fine meshes (counted on the generated meshes)
COUNTS = {
    "triangles": (2, 0.5), "irregular_triangles": (2, 0.5), "quads": (1, 1), "concave": (1, 2), "voronoi": (1, 2),
    "sphere_triangles": (20, 0.5), "sphere_quads": (6, 1), "sphere_concave": (6, 2), "sphere_hexagons": (10, 2),
    "sphere_voronoi": (1, 2), "torus": (6, 0.5), "tets": (6, 0.17), "hexes": (1, 1), "pyramids": (6, 0.34),
    "prisms": (2, 0.5), "truncated": (9, 0.6), "truncated_octahedra": (3, 7), "voronoi_cube": (1, 6),
    "mixed": (4.4, 0.4), "ball_hexes": (8, 1), "ball_tets": (48, 0.17),
}
assert set(COUNTS) == set(FAMILIES)


# the Python generator behind each family (a name users bring from the Python API)
GENERATOR_FAMILIES = {
    "triangle_square": "triangles", "irregular_triangle_square": "irregular_triangles", "quad_square": "quads",
    "concave_square": "concave", "voronoi_square": "voronoi", "triangle_sphere": "sphere_triangles",
    "quad_sphere": "sphere_quads", "concave_sphere": "sphere_concave", "hex_sphere": "sphere_hexagons",
    "voronoi_sphere": "sphere_voronoi", "torus_surface": "torus", "tet_cube": "tets", "hex_cube": "hexes",
    "pyramid_cube": "pyramids", "prism_cube": "prisms", "truncated_cube": "truncated",
    "truncated_octahedra_cube": "truncated_octahedra", "mixed_cube": "mixed", "hex_ball": "ball_hexes",
    "tet_ball": "ball_tets",
}


def family_hint(name: str) -> str:
    """"; did you mean ..." for an unknown family name: the family of a Python generator's
    name (``voronoi_square`` -> ``voronoi``), else the closest family names."""
    if name in GENERATOR_FAMILIES:
        return f"; {name} is the Python generator of family {GENERATOR_FAMILIES[name]!r}: use generate: " \
               f"{GENERATOR_FAMILIES[name]}"
    return hint(name, FAMILIES)


def family(name: str) -> Family:
    """The :class:`Family` of ``name``, or a MeshError with the closest names."""
    if name not in FAMILIES:
        raise MeshError(f"unknown mesh family {name!r}{family_hint(name)} (available: {', '.join(FAMILIES)})")
    return FAMILIES[name]


def generate(family_name: str, level: int = 0, *, cells: int | None = None, n: int | None = None, seed: int = 0,
             domain=None, **options) -> Mesh:
    """A mesh of a generated family at a refinement level.

    Parameters
    ----------
    family_name : str
        One of ``FAMILIES`` (``polyfem list families``).
    level : int
        Refinement level; every level halves the mesh size.
    cells : int, optional
        Approximate number of cells at level 0 (default 16 in 2D, 8 in 3D).
    n : int, optional
        Subdivisions per side at level 0 instead of ``cells`` (structured families).
    seed : int
        Random seed (Voronoi and irregular families, jitter, perturb).
    domain : dict, optional
        ``{"box": [lo, hi]}`` (square and cube families; ``n`` / ``cells`` then count
        along the shortest side) or ``{"quad": [p0, p1, p2, p3]}`` (square families: the
        bilinear image of the unit square). See :mod:`polyfem.mesh.generate.domain`.
    **options
        Family options (:data:`OPTIONS`): those of the family, and ``perturb`` for every
        family.

    Returns
    -------
    Mesh
    """
    return family(family_name).mesh(level, cells=cells, n=n, seed=seed, domain=domain, **options)

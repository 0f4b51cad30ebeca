"""Morton partitions and cell sub-meshes (polyfem/mesh/partition.py)."""

import numpy as np
import pytest

import polyfem
from polyfem.mesh.generate import generate
from polyfem.mesh.partition import cell_submesh, morton_keys, sfc_partition


def test_morton_keys_and_balanced_parts():
    pts = np.array([[0.0, 0], [1, 0], [0, 1], [1, 1]])
    assert list(np.argsort(morton_keys(pts))) == [0, 1, 2, 3]  # the Z order
    m = generate("voronoi_cube", 1)
    part = sfc_partition(m, 3)
    assert np.ptp(np.bincount(part)) <= 1 and len(np.bincount(part)) == 3
    # parts are compact: far fewer cut faces than a random split of the same sizes
    fc = m.face_cells
    inner = fc[:, 1] >= 0
    cut = np.mean(part[fc[inner, 0]] != part[fc[inner, 1]])
    rnd = np.random.default_rng(0).permutation(part)
    assert cut < 0.5 * np.mean(rnd[fc[inner, 0]] != rnd[fc[inner, 1]])
    with pytest.raises(polyfem.MeshError, match="4 parts of 3 cells"):
        sfc_partition(polyfem.Mesh(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [2, 0]]), [[0, 1, 2], [0, 2, 3], [1, 4, 2]]), 4)


@pytest.mark.parametrize("family", ["triangles", "voronoi_cube", "mixed"])
def test_cell_submesh_of_everything_is_the_mesh(family):
    m = generate(family, 1)
    sub, vmap = cell_submesh(m, np.ones(m.n_cells, bool))
    assert sub.n_cells == m.n_cells and np.array_equal(vmap, np.arange(m.n_vertices))
    assert abs(polyfem.stiffness(sub, "vr") - polyfem.stiffness(m, "vr")).max() < 1e-14


@pytest.mark.parametrize("family", ["voronoi_cube", "mixed", "voronoi"])
def test_a_part_is_the_mesh_its_cells_would_make(family):
    """Mesh.of_cells skips validation: the result equals the validated mesh of the same
    cells (the same operators, volumes and boundary)."""
    from polyfem.mesh.mesh import CellLoops

    m = generate(family, 1)
    part = sfc_partition(m, 3)
    sub, vmap = cell_submesh(m, part == 1)
    if m.kind == "volume":
        loops, owner = sub.cell_face_loops
        ref = polyfem.Mesh(sub.points, cells=CellLoops(loops, owner))
        assert np.allclose(sub.cell_volumes, ref.cell_volumes)
        assert np.allclose(sub.cell_volumes, m.cell_volumes[np.flatnonzero(part == 1)])
    else:
        ref = polyfem.Mesh(sub.points, sub.faces)
    assert np.array_equal(np.sort(sub.boundary_vertices), np.sort(ref.boundary_vertices))
    for el in ("vr", "diamond"):
        assert abs(polyfem.stiffness(sub, el) - polyfem.stiffness(ref, el)).max() < 1e-12

"""Morton partitions, cell sub-meshes and mesh parts (polyfem/mesh/partition.py), slabs of the
grid families generated per rank (polyfem/mesh/generate/slab.py)."""

import numpy as np
import pytest

import polyfem
from polyfem.mesh.generate import generate
from polyfem.mesh.partition import cell_submesh, mesh_part, morton_keys, sfc_partition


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


@pytest.mark.parametrize("family", ["hexes", "tets", "prisms", "pyramids"])
@pytest.mark.parametrize("parts, jitter", [(1, 0.0), (2, 0.0), (3, 0.0), (3, 0.3)])
def test_a_generated_slab_is_the_part_of_the_whole_mesh(family, parts, jitter):
    """Each rank's slab, generated alone, has the cells, coordinates (jittered: the serial
    generator's moves), owners and global indices of the whole mesh's part (its halo as
    large or larger)."""
    from polyfem.mesh.generate.families import FAMILIES
    from polyfem.mesh.generate.slab import slab_part

    n = FAMILIES[family].size_at(1) if family == "hexes" else 3
    whole = generate(family, n=n, jitter=jitter, seed=7)
    counts = np.zeros(whole.n_cells, dtype=int)
    layer = (np.arange(whole.n_cells) % n**3) // (n * n)
    cut = layer * parts // n
    for rank in range(parts):
        p = slab_part(family, n, rank, parts, jitter=jitter, seed=7)
        ref = mesh_part(whole, cut, rank)
        assert np.array_equal(p.mesh.points, whole.points[p.gid])
        # the same cells (as sets of global vertices), the part's halo inside the slab's
        ref_cells = {tuple(sorted(ref.gid[c])) for c in np.split(ref.mesh.cell_vertices.values,
                                                                   ref.mesh.cell_vertices.offsets[1:-1])}
        got = np.split(p.mesh.cell_vertices.values, p.mesh.cell_vertices.offsets[1:-1])
        slab_cells = {tuple(sorted(p.gid[c])) for c in got}
        assert ref_cells <= slab_cells
        wc = whole.cell_vertices
        for c, g in zip(got, p.cell_gid):
            assert set(p.gid[c]) == set(wc.values[wc.offsets[g]:wc.offsets[g + 1]])
        own = dict(zip(ref.gid, ref.owner))
        assert all(own.get(g, o) == o for g, o in zip(p.gid, p.owner))
        counts[p.cell_gid[p.owned]] += 1
        assert set(p.cell_gid[p.owned]) == set(np.flatnonzero(cut == rank))
    assert (counts == 1).all()


def test_the_cell_graph_and_metis_parts():
    """The dual graph of a hexahedral grid has 2·3n²(n−1) directed edges (interior faces);
    METIS cuts it into balanced parts with fewer cut faces than the Morton curve here."""
    pytest.importorskip("pymetis")
    from polyfem.mesh.partition import cell_graph, metis_partition

    n = 6
    m = generate("hexes", n=n)
    xadj, adjncy = cell_graph(m)
    assert xadj[-1] == 2 * 3 * n * n * (n - 1) and len(adjncy) == xadj[-1]
    a = np.repeat(np.arange(m.n_cells), np.diff(xadj))
    pairs = set(zip(a.tolist(), adjncy.tolist()))
    assert all((j, i) in pairs for i, j in pairs)  # symmetric
    poly = generate("voronoi", 2)
    xp, ap = cell_graph(poly)
    assert xp[-1] == 2 * int((poly.edge_face_counts == 2).sum())
    for mesh in (m, generate("voronoi_cube", 1)):
        part = metis_partition(mesh, 4)
        counts = np.bincount(part, minlength=4)
        assert counts.min() >= 0.9 * mesh.n_cells / 4
        x, adj = cell_graph(mesh)
        src = np.repeat(np.arange(mesh.n_cells), np.diff(x))
        cut = int((part[src] != part[adj]).sum())
        morton = sfc_partition(mesh, 4)
        assert cut <= int((morton[src] != morton[adj]).sum())
    with pytest.raises(polyfem.MeshError, match="9 parts of 8 cells"):
        metis_partition(generate("hexes", n=2), 9)


@pytest.mark.parametrize("family, level", [("voronoi", 2), ("triangles", 2), ("mixed", 1), ("voronoi_cube", 1)])
def test_every_facet_is_owned_by_one_part_which_holds_its_cells(family, level):
    """owned_facets: each edge (polygon mesh) or face (volume mesh) of the whole mesh is
    owned by exactly one of 3 parts, the part of its lowest-numbered cell, and that part
    holds all of the facet's cells."""
    m = generate(family, level)
    cut = sfc_partition(m, 3)
    if m.tdim == 3:
        whole = [frozenset(f) for f in m.faces]
        cells_of = [set(c[c >= 0]) for c in m.face_cells]
    else:
        whole = [frozenset(e) for e in m.edges.tolist()]
        cells_of = [set() for _ in whole]
        for e, c in zip(m.face_edges.tolist(), m.faces.row_of.tolist()):
            cells_of[e].add(c)
    index = {f: i for i, f in enumerate(whole)}
    owners = np.zeros(len(whole), dtype=int)
    for rank in range(3):
        p = mesh_part(m, cut, rank)
        own = p.owned_facets()
        assert own.shape == ((p.mesh.n_faces,) if m.tdim == 3 else (len(p.mesh.edges),))
        facets = p.mesh.faces if m.tdim == 3 else p.mesh.edges.tolist()
        held = set(p.cell_gid.tolist())
        for i in np.flatnonzero(own):
            g = index[frozenset(p.gid[list(facets[i])].tolist())]
            owners[g] += 1
            assert cells_of[g] <= held and cut[min(cells_of[g])] == rank
    assert (owners == 1).all()

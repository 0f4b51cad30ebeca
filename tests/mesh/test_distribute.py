"""Getting a rank its part (polyfem/mesh/distribute.py), without MPI: a loop-back
communicator stands in for one rank (the two-rank runs are in tests/problems/test_distributed.py)."""

from collections import deque

import numpy as np
import pytest

import polyfem.mesh.distribute as dist
from polyfem import MeshError
from polyfem.mesh.generate import generate
from polyfem.mesh.partition import mesh_part, sfc_partition


class LoopComm:
    """One rank that receives what it sent (as MPI's point-to-point calls would deliver it)."""

    def __init__(self, size=1):
        self.size, self.queue = size, deque()

    def Get_rank(self):
        return 0

    def Get_size(self):
        return self.size

    def send(self, obj, dest, tag):
        self.queue.append(obj)

    def recv(self, source, tag):
        return self.queue.popleft()

    def Send(self, buf, dest, tag):
        self.queue.append(np.array(buf, copy=True))

    def Recv(self, buf, source, tag):
        buf[...] = self.queue.popleft()

    def allgather(self, x):
        return [x] * self.size


def test_an_object_travels_in_chunks(monkeypatch):
    monkeypatch.setattr(dist, "CHUNK", 1000)  # many messages for one part
    comm = LoopComm()
    part = mesh_part(generate("voronoi_cube", 1), sfc_partition(generate("voronoi_cube", 1), 3), 1)
    dist.send_object(comm, ("part", part), 0)
    assert len(comm.queue) > 10
    kind, back = dist.recv_object(comm, 0)
    assert kind == "part" and np.array_equal(back.gid, part.gid) and back.mesh.n_cells == part.mesh.n_cells
    assert np.array_equal(back.mesh.cells.values, part.mesh.cells.values)


def test_one_rank_reads_a_pvtu_of_one_piece_and_scatters_a_mesh(tmp_path):
    from polyfem.report.vtu import write_piece
    from polyfem.results import LevelResult

    m = generate("mixed", 0)
    p = mesh_part(m, np.zeros(m.n_cells, dtype=np.int64), 0)
    lv = LevelResult(label="x", mesh=p.mesh, n_dofs=0, h=1.0, u=np.zeros(m.n_vertices), dof_positions=m.points,
                     errors={}, timings={}, vertex_dofs=np.arange(m.n_vertices), part=p)
    assert write_piece(tmp_path / "one.pvtu", lv, index=True) == [str(tmp_path / "one_rank0.vtu"),
                                                                   str(tmp_path / "one.pvtu")]
    got = dist.read_part(tmp_path / "one.pvtu", LoopComm())
    assert got.parts == 1 and got.owned.all() and np.array_equal(got.gid, np.arange(m.n_vertices))
    assert got.n_global_cells == m.n_cells and np.array_equal(got.mesh.points, m.points)
    assert dist.scatter_part(LoopComm(), lambda: m).mesh is m  # one rank: the mesh itself


def test_an_error_on_the_root_reaches_the_other_ranks():
    comm = LoopComm(size=2)

    def bad():
        raise MeshError("broken.obj:3: a face with 2 vertices")

    with pytest.raises(MeshError, match="broken.obj:3"):
        dist.scatter_part(comm, bad)
    kind, name, msg = dist.recv_object(comm, 0)  # what rank 1 gets: the same error
    assert (kind, name) == ("error", "MeshError") and "broken.obj:3" in msg


@pytest.mark.parametrize("fmt", ["pvtu", "xdmf"])
def test_a_rank_reads_its_own_piece(tmp_path, fmt):
    """Pieces of 3 ranks (VTU or XDMF): rank 1 of 3 reads only its own piece, which is its part."""
    from polyfem.report.vtu import write_piece
    from polyfem.report.xdmf import write_xdmf_piece
    from polyfem.results import LevelResult

    m = generate("voronoi_cube", 1)
    cut = sfc_partition(m, 3)
    index = tmp_path / f"level.{fmt}"
    for rank in range(3):
        p = mesh_part(m, cut, rank)
        lv = LevelResult(label="x", mesh=p.mesh, n_dofs=0, h=1.0, u=np.zeros(p.mesh.n_vertices),
                         dof_positions=p.mesh.points, errors={}, timings={}, vertex_dofs=np.arange(p.mesh.n_vertices),
                         part=p)
        (write_piece if fmt == "pvtu" else write_xdmf_piece)(index, lv, index=rank == 0)
    comm = LoopComm(size=3)
    comm.Get_rank = lambda: 1
    (tmp_path / f"level_rank0.{'vtu' if fmt == 'pvtu' else 'h5'}").unlink()  # another rank's piece is not read
    got = dist.read_part(index, comm)
    ref = mesh_part(m, cut, 1)
    assert got.rank == 1 and got.parts == 3
    assert np.array_equal(got.mesh.points, ref.mesh.points) and np.array_equal(got.gid, ref.gid)
    assert np.array_equal(got.owner, ref.owner) and np.array_equal(got.owned, ref.owned)
    assert np.array_equal(got.cell_gid, ref.cell_gid)
    assert np.allclose(got.mesh.cell_volumes, ref.mesh.cell_volumes)

"""Getting every MPI rank its part of a mesh (:class:`~polyfem.mesh.partition.MeshPart`)
without every rank holding the whole mesh.

- :func:`scatter_part`: rank 0 reads or generates the mesh, cuts it along the Morton curve
  and sends every rank its part (with the halo); the other ranks never hold the whole mesh.
- :func:`read_part`: the pieces of a distributed polyfem run (a ``.pvtu`` or ``.xdmf``
  index; one piece per rank, each with its ghost cells, global vertex and cell indices and
  the vertex owners): every rank reads its own piece. An index of another number of pieces
  is read whole by rank 0 (:func:`polyfem.mesh.io.read_pieces`) and scattered.
- Grid families are generated per rank: :mod:`polyfem.mesh.generate.slab`.

``comm`` is an mpi4py communicator; this module does not import MPI itself.
"""

from __future__ import annotations

import pickle

import numpy as np

from polyfem import errors
from polyfem.errors import PolyfemError
from polyfem.mesh.io import GHOST, mesh_pieces, read_piece, read_pieces
from polyfem.mesh.partition import MeshPart, mesh_part, sfc_partition, vertex_owners


#: bytes per MPI message: MPI 3 counts are 32-bit ints, so a part is sent in pieces of 1 GiB
CHUNK = 1 << 30


def raise_on_every_rank(comm, failure):
    """Collective: ``failure`` is None or (error class name, message) of this rank; when any
    rank failed, every rank raises the first failure (of the same polyfem error class), so
    no rank is left waiting in a later collective call."""
    failures = [f for f in comm.allgather(failure) if f is not None]
    if failures:
        kind, msg = failures[0]
        raise getattr(errors, kind, errors.PolyfemError)(msg)


def on_every_rank(comm, fn):
    """Collective: ``fn()`` on this rank; a PolyfemError on any rank is raised on every rank
    (:func:`raise_on_every_rank`). Returns what ``fn`` returned."""
    failure = result = None
    try:
        result = fn()
    except PolyfemError as exc:
        failure = failure_of(exc)
    raise_on_every_rank(comm, failure)
    return result


def failure_of(exc: PolyfemError) -> tuple[str, str]:
    """The (class name, message) of an error, as :func:`raise_on_every_rank` takes it."""
    return type(exc).__name__, str(exc)


def send_object(comm, obj, dest: int, tag: int = 7):
    """Send a Python object of any size: its pickle in messages of at most :data:`CHUNK`
    bytes (mpi4py's ``send`` of one pickle fails beyond 2 GiB on MPI 3)."""
    data = np.frombuffer(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL), dtype=np.uint8)
    comm.send(len(data), dest=dest, tag=tag)
    for i in range(0, len(data), CHUNK):
        comm.Send(data[i:i + CHUNK], dest=dest, tag=tag + 1)


def recv_object(comm, source: int, tag: int = 7):
    """Receive what :func:`send_object` sent."""
    n = comm.recv(source=source, tag=tag)
    data = np.empty(n, dtype=np.uint8)
    for i in range(0, n, CHUNK):
        comm.Recv(data[i:i + CHUNK], source=source, tag=tag + 1)
    return pickle.loads(data)


def scatter_part(comm, load, root: int = 0, partition=sfc_partition) -> MeshPart:
    """This rank's part of the mesh that ``load()`` returns on rank ``root``: the root cuts
    it (``partition(mesh, parts)``: :func:`~polyfem.mesh.partition.sfc_partition` or
    :func:`~polyfem.mesh.partition.metis_partition`) and sends every rank its part, one
    after the other. An error on the root (a bad file) is raised on every rank."""
    rank, size = comm.Get_rank(), comm.Get_size()
    if rank == root:
        try:
            mesh = load()
            cut = partition(mesh, size)
        except PolyfemError as exc:
            for r in range(size):
                if r != root:
                    send_object(comm, ("error", *failure_of(exc)), r)
            raise
        mine, owners = None, vertex_owners(mesh, cut)
        for r in range(size):
            p = mesh_part(mesh, cut, r, owners)
            if r == root:
                mine = p
            else:
                send_object(comm, ("part", p), r)
        return mine
    msg = recv_object(comm, root)
    if msg[0] == "error":
        raise getattr(errors, msg[1], errors.PolyfemError)(msg[2])
    return msg[1]


def read_part(path, comm, partition=sfc_partition) -> MeshPart:
    """This rank's part of the mesh of the pieces (``.pvtu`` or ``.xdmf`` index) of a
    distributed polyfem run:
    its own piece when there is one piece per rank, else the whole mesh read on rank 0
    (:func:`polyfem.mesh.io.read_pieces`) and scattered (:func:`scatter_part`)."""
    pieces = mesh_pieces(path)
    rank, size = comm.Get_rank(), comm.Get_size()
    if len(pieces) != size:
        return scatter_part(comm, lambda: read_pieces(path), partition=partition)
    mesh, pd, cd = on_every_rank(comm, lambda: read_piece(pieces[rank]))
    gid, owner = pd["polyfem_gid"].astype(np.int64).ravel(), pd["polyfem_owner"].astype(np.int64).ravel()
    cell_gid = cd["polyfem_cell_gid"].astype(np.int64)
    got = comm.allgather((int(gid.max(initial=-1)) + 1, int(cell_gid.max(initial=-1)) + 1))
    nv, nc = (max(s[k] for s in got) for k in (0, 1))
    out = MeshPart(mesh, gid, owner, cd[GHOST] == 0, cell_gid, rank, size, nv, nc)
    return out.check(str(pieces[rank]))

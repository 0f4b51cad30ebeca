"""Polyhedral meshes of a surface (mesh.polyhedral) against the tetrahedra they are the dual of.

    python scripts/polyhedral_quality.py [--sizes 0.5 0.3 0.2] [--bunny]

For the unit sphere (``sphere_triangles`` level 2) and, with ``--bunny``, the Stanford bunny
of ../shared/data/models (holes closed, 95 % of its triangles removed, fTetWild simplifying
within 1 %), at each tetrahedra edge length: the fTetWild tetrahedra and their dual, in the
measures of ``polyfem info`` (cells, faces per cell, the thinnest cell, non-planar and
non-convex faces, face edge ratios), and the conditioning of the Dirichlet stiffness
(all boundary DoFs fixed): κ = λmax / λmin of P1 on the tetrahedra and of vr and diamond on
the dual, and the same for the mass-scaled operator D^-1/2 K D^-1/2 (D = diag K), which is
what a Jacobi-preconditioned CG sees. Prints one Markdown table.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import polyfem  # noqa: E402
from polyfem.mesh.generate import generate, tetrahedralize, tet_dual  # noqa: E402
from polyfem.mesh.generate.tetrahedralize import decimated  # noqa: E402
from polyfem.mesh.holes import fill_holes  # noqa: E402
from polyfem.mesh.quality import cell_thinness  # noqa: E402

MODELS = Path(__file__).resolve().parents[2] / "shared" / "data" / "models"


def kappa(K: sp.csr_matrix, free: np.ndarray) -> tuple[float, float]:
    """κ of K restricted to ``free`` and of its Jacobi-scaled form."""
    A = K[free][:, free].tocsc()
    out = []
    for M in (A, sp.diags(1 / np.sqrt(A.diagonal())) @ A @ sp.diags(1 / np.sqrt(A.diagonal()))):
        hi = spla.eigsh(M, 1, which="LA", return_eigenvectors=False, tol=1e-6)[0]
        lo = spla.eigsh(M, 1, sigma=0, which="LM", return_eigenvectors=False, tol=1e-6)[0]
        out.append(hi / lo)
    return out[0], out[1]


def row(name, mesh, element):
    info = mesh.info()
    K = polyfem.stiffness(mesh, element)
    layout = polyfem.get_element(element, mesh).layout(mesh)
    free = np.setdiff1d(np.arange(layout.n_dofs), layout.boundary_dofs(mesh))
    k, kj = kappa(K, free)
    return (f"| {name} | {element} | {mesh.n_cells} | {layout.n_dofs} | {mesh.cells.lengths.mean():.1f} | "
            f"{cell_thinness(mesh).min():.3g} | {info.get('nonplanar_faces', 0)} | {info['nonconvex_faces']} | "
            f"{info['face_edge_ratio_max']:.3g} | {k:.3g} | {kj:.3g} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.5, 0.3, 0.2])
    ap.add_argument("--bunny", action="store_true")
    ap.add_argument("--bunny-sizes", type=float, nargs="+", default=[0.016, 0.01])
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    surfaces = [("sphere", generate("sphere_triangles", 2), args.sizes, {})]
    if args.bunny and (MODELS / "stanford-bunny.obj").is_file():
        bunny = decimated(fill_holes(polyfem.read_mesh(MODELS / "stanford-bunny.obj"), keep=None), 0.95)
        surfaces.append(("bunny", bunny, args.bunny_sizes, {"simplify": True, "epsilon": 0.01}))
    print("| mesh | element | cells | DoFs | faces/cell | thinnest cell | non-planar faces | non-convex faces "
          "| face edge ratio | κ(K) | κ(D^-½ K D^-½) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, surface, sizes, opts in surfaces:
        for h in sizes:
            tets = tetrahedralize(surface, edge_length=h, **opts)
            dual = tet_dual(tets)
            print(row(f"{name} tets h={h:g}", tets, "p1"), flush=True)
            for el in ("vr", "diamond"):
                print(row(f"{name} dual h={h:g}", dual, el), flush=True)


if __name__ == "__main__":
    main()

"""Gauss-Seidel sweeps over a symmetric matrix's halves (``polyfem.halves``) against pyamg's
sweeps over the CSR matrix, on the Dirichlet-reduced vr Poisson systems of Voronoi cubes.

    python scripts/bench_sweeps.py [--cells 30000] [--orders 1 2] [--repeat 5]

Per system, in one run (best of ``--repeat``): the product with the CSR matrix and with its
halves; pyamg's forward and backward sweep (``amg_core.gauss_seidel``, the kernel of its
smoothers; the forward sweep with the residual b − A x that the cycle restricts) against
the halves' forward sweep (which returns that residual) and backward sweep; the build of the halves in the matrix's own arrays. For order 1 also the whole
AMG-CG solve, its setup and its CG part: polyfem's (``solvers.solve``, the cycle over
halves; single precision from 10⁵ unknowns) against CG with pyamg's own preconditioner on
the same Ruge–Stüben hierarchy (forward Gauss-Seidel before, backward after the coarse
correction), both on the diagonally scaled system.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def best(f, repeat):
    t = np.inf
    for _ in range(repeat):
        s = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - s)
    return t


def system(cells: int, order: int):
    from polyfem.elements import get_element
    from polyfem.mesh.generate import voronoi_cube
    from polyfem.problems import Poisson
    from polyfem.sparse import principal_submatrix

    mesh = voronoi_cube(cells, seed=1, lloyd=2)
    K, b, u, fixed, _, free = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z").system(
        mesh, get_element("vr", mesh, order=order))
    rhs = b[free] - (K @ np.where(fixed, u, 0.0))[free]
    return principal_submatrix(K, free), rhs


def forward(A, x, b):
    """pyamg's forward sweep from zero and the residual the cycle restricts."""
    from pyamg.amg_core import gauss_seidel

    x[:] = 0.0
    gauss_seidel(A.indptr, A.indices, A.data, x, b, 0, A.shape[0], 1)
    return b - A @ x


def owning(A):
    return sp.csr_matrix((A.data.copy(), A.indices.copy(), A.indptr.copy()), shape=A.shape)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, default=30_000)
    ap.add_argument("--orders", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)

    import pyamg
    from pyamg.amg_core import gauss_seidel
    import scipy.sparse.linalg as spla

    from polyfem import solvers
    from polyfem.halves import SymmetricHalves

    r = args.repeat
    print(f"{'order':>5} {'unknowns':>9} {'nonzeros':>10} {'what':>28} {'CSR (pyamg) s':>14} {'halves s':>9} "
          f"{'halves / CSR':>12}")
    for order in args.orders:
        A, b = system(args.cells, order)
        n = A.shape[0]
        t = time.perf_counter()
        H = SymmetricHalves.from_csr(owning(A), overwrite=True)
        build = time.perf_counter() - t
        rng = np.random.default_rng(0)
        x0 = rng.random(n)
        x = np.zeros(n)
        rows = [
            ("product", best(lambda: A @ x0, r), best(lambda: H @ x0, r)),
            ("forward sweep + residual", best(lambda: forward(A, x, b), r), best(lambda: H.forward(b, 1), r)),
            ("backward sweep", best(lambda: gauss_seidel(A.indptr, A.indices, A.data, x, b, n - 1, -1, -1), r),
             best(lambda: H.backward(x0.copy(), b, 1), r)),
        ]
        for what, a, h in rows:
            print(f"{order:>5} {n:>9} {A.nnz:>10} {what:>28} {a:>14.4f} {h:>9.4f} {h / a:>12.2f}")
        print(f"{order:>5} {n:>9} {A.nnz:>10} {'build in A arrays':>28} {'':>14} {build:>9.2f}")
        if order == 1:
            t = time.perf_counter()
            xs, info = solvers.solve(owning(A), b, "amg", 1e-10, dim=3, overwrite=True)
            ours = time.perf_counter() - t
            t = time.perf_counter()
            ml = pyamg.ruge_stuben_solver(A, max_coarse=500,
                                          presmoother=("gauss_seidel", {"sweep": "forward"}),
                                          postsmoother=("gauss_seidel", {"sweep": "backward"}))
            peer_setup = time.perf_counter() - t
            its = []
            dh = np.sqrt(A.diagonal())  # the same symmetric scaling as polyfem's CG
            M = ml.aspreconditioner()
            As = spla.LinearOperator(A.shape, matvec=lambda y: (A @ (np.ravel(y) / dh)) / dh, dtype=float)
            Ms = spla.LinearOperator(A.shape, matvec=lambda q: M.matvec(np.ravel(q) * dh) * dh, dtype=float)
            y, _ = spla.cg(As, b / dh, rtol=1e-10, M=Ms, callback=lambda xk: its.append(1))
            peer = time.perf_counter() - t
            assert np.linalg.norm(y / dh - xs) <= 1e-6 * np.linalg.norm(xs)
            for what, a, h in (("AMG setup", peer_setup, info.setup),
                               ("CG (iterations)", peer - peer_setup, ours - info.setup)):
                print(f"{order:>5} {n:>9} {A.nnz:>10} {what:>28} {a:>14.2f} {h:>9.2f} {h / a:>12.2f}")
            print(f"{order:>5} {n:>9} {A.nnz:>10} {'AMG-CG solve (iterations)':>28} "
                  f"{f'{peer:.2f} ({len(its)})':>14} {f'{ours:.2f} ({info.iterations})':>9} {ours / peer:>12.2f}")
        del A, H
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

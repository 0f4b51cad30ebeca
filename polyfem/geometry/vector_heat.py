"""The vector heat method (Sharp, Soliman & Crane 2019, *The vector heat method*, ACM TOG
38(3)): parallel transport of tangent vectors along shortest geodesics and the logarithmic
map, by short-time heat flow of vectors, on triangle and polygon meshes with any element.

Tangent vectors at vertex i are complex numbers in the frame (e1_i, e2_i) of
:func:`~polyfem.geometry.curvature.tangent_frames` around the area-weighted vertex normal.
The connection Laplacian is built from the scalar stiffness K of the element: every
coupling K_ij (i ≠ j) is multiplied by the rotation r_ij that carries T_j to T_i along the
chord from j to i,

    L∇_ij = K_ij r_ij,  r_ij = exp(ι (θ_ij − θ_ji + π)),  L∇_ii = K_ii,

θ_ij the angle of x_j − x_i projected into T_i (Sharp et al. 2019, Sec. 5.1, with the
chord's extrinsic direction in place of the rescaled intrinsic angles). For cotan it is the
triangle connection Laplacian; for a polygon element (diamond, vr, harmonic, ...) the
couplings between all corners of a face are rotated alike, which gives a connection
Laplacian on polygon meshes (de Goes, Butts & Desbrun 2020 build one from per-face
tangent spaces instead). L∇ is Hermitian, and a field parallel along every coupling is in
its null space, as constants are in K's.

Algorithm 1 of the paper: with M the lumped mass and t = h²,
    (M + t L∇) Y = Y0,  (M + t K) u = |Y0|,  (M + t K) φ = 1_sources,
    X = (Y / |Y|) (u / φ).
The logarithmic map (after Sec. 8.2): the reference H is the transport of e1 from the
source, the radius r the heat-method distance of the element and the radial direction R
that of its gradient (see :meth:`VectorHeat.log_map` for why not the paper's diffused
one-ring); log(x) = r R conj(H) / ‖R H‖ in the source's frame.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.assembly import mass, stiffness
from polyfem.errors import ElementError
from polyfem.geometry.curvature import tangent_frames, tangent_gradient_operator, vertex_normals
from polyfem.geometry.geodesics import HeatGeodesics
from polyfem.geometry.laplacians import vertex_element
from polyfem.solvers import factorized


def _angles_in_frames(X, e1, e2, i, j) -> np.ndarray:
    """The angle of x_j − x_i in the tangent frame of i, for arrays of pairs."""
    v = X[j] - X[i]
    return np.arctan2(np.einsum("nd,nd->n", v, e2[i]), np.einsum("nd,nd->n", v, e1[i]))


class VectorHeat:
    """Vector heat method on a surface mesh: build once, query many sources.

    Parameters
    ----------
    mesh : surface Mesh (triangles or polygons)
    element : "cotan" / "p1" or any element with a stiffness on the vertices (diamond, vr,
        harmonic, aw11, ... on polygons) and a gradient for the log map's distance
    t : diffusion time (default h², the squared mean edge length)

    Attributes
    ----------
    e1, e2, normals : (n, 3) the vertex tangent frames (vectors are returned in 3D, and the
        log map in the source's (e1, e2))
    connection : (n, n) complex CSR, the connection Laplacian L∇
    """

    def __init__(self, mesh, element="p1", t: float | None = None, **params):
        if mesh.kind not in ("surface", "planar"):
            raise ElementError(f"vector heat: a surface or planar mesh is needed, got a {mesh.kind} mesh")
        self.mesh, self.element, self.params = mesh, element, params
        el = vertex_element(mesh, element, "vector heat", **params)
        K = stiffness(mesh, el).tocoo()
        Ml = mass(mesh, el, lumped=True)
        d = Ml.diagonal()
        if abs(Ml - sp.diags(d)).max() > 0:  # a lumped mass that couples vertices: row sums
            d = np.asarray(mass(mesh, el).sum(axis=1)).ravel()
        if (d <= 0).any():
            raise ElementError(f"vector heat: vertex {int(np.flatnonzero(d <= 0)[0])} has no mass (drop unused vertices)")
        X = np.asarray(mesh.points, dtype=float)
        if mesh.kind == "planar":  # the plane z = 0, normal +z
            X = np.c_[X[:, :2], np.zeros(len(X))]
            self.normals = np.broadcast_to([0.0, 0.0, 1.0], X.shape).copy()
        else:
            self.normals = vertex_normals(mesh)
        self._X = X
        self.e1, self.e2 = tangent_frames(self.normals)
        i, j, k = K.row, K.col, K.data
        off = i != j
        theta_ij = _angles_in_frames(X, self.e1, self.e2, i[off], j[off])
        theta_ji = _angles_in_frames(X, self.e1, self.e2, j[off], i[off])
        r = np.ones(len(i), dtype=complex)
        r[off] = np.exp(1j * (theta_ij - theta_ji + np.pi))
        n = mesh.n_vertices
        self.connection = sp.csr_matrix((k * r, (i, j)), shape=(n, n))
        self.t = float(mesh.mean_edge_length) ** 2 if t is None else float(t)
        if not (np.isfinite(self.t) and self.t > 0):
            raise ElementError(f"vector heat: t must be a positive number, got {t!r}")
        self._mass = d
        Kc = K.tocsr()
        self._scalar = factorized((sp.diags(d) + self.t * Kc).tocsc())
        # the Hermitian system as a real symmetric one of twice the size: [[Re, −Im], [Im, Re]]
        A = sp.diags(d.astype(complex)) + self.t * self.connection
        self._vector = factorized(sp.bmat([[A.real, -A.imag], [A.imag, A.real]]).tocsc())
        self._geodesics = None
        self._gradient = None

    def _solve_vector(self, y0: np.ndarray) -> np.ndarray:
        n = len(y0)
        x = self._vector(np.r_[y0.real, y0.imag])
        return x[:n] + 1j * x[n:]

    def to_complex(self, vertices, vectors) -> np.ndarray:
        """3D vectors at ``vertices`` as complex numbers in their tangent frames (the normal
        part dropped)."""
        V = np.atleast_2d(np.asarray(vectors, dtype=float))
        return np.einsum("nd,nd->n", V, self.e1[vertices]) + 1j * np.einsum("nd,nd->n", V, self.e2[vertices])

    def to_3d(self, z: np.ndarray) -> np.ndarray:
        """(n,) complex tangent vectors as (n, 3) vectors."""
        return z.real[:, None] * self.e1 + z.imag[:, None] * self.e2

    def _sources(self, sources):
        s = np.atleast_1d(np.asarray(sources, dtype=np.int64)).ravel()
        n = self.mesh.n_vertices
        if not len(s) or s.min() < 0 or s.max() >= n or len(np.unique(s)) != len(s):
            raise ElementError(f"vector heat: sources must be distinct vertex indices in [0, {n - 1}], got "
                               f"{s[:5].tolist()}")
        return s

    def transport(self, sources, vectors) -> np.ndarray:
        """(n, 3) the tangent vectors at ``sources`` (3D, projected into their tangent planes)
        transported along shortest geodesics to every vertex; with several sources the
        nearest one's direction wins and the magnitudes are interpolated (Algorithm 1)."""
        s = self._sources(sources)
        V = np.asarray(vectors, dtype=float).reshape(len(s), 3)
        z0 = self.to_complex(s, V)
        if (np.abs(z0) == 0).any():
            raise ElementError("vector heat: a source vector is normal to the surface (no tangent part)")
        n = self.mesh.n_vertices
        y0 = np.zeros(n, dtype=complex)
        y0[s] = z0
        Y = self._solve_vector(self._mass * y0)
        b = np.zeros(n)
        b[s] = np.abs(z0)
        u = self._scalar(self._mass * b)
        ind = np.zeros(n)
        ind[s] = 1.0
        phi = self._scalar(self._mass * ind)
        mag = np.abs(Y)
        Z = np.where(mag > 0, Y / np.where(mag > 0, mag, 1.0), 0.0) * (u / phi)
        return self.to_3d(Z)

    def _tangent_gradient(self, f: np.ndarray) -> np.ndarray:
        """(n,) complex: the gradient of a vertex function in each tangent frame, fitted by
        least squares over the couplings of K (built once)."""
        if self._gradient is None:
            C = self.connection.tocoo()
            keep = C.row != C.col
            self._gradient = tangent_gradient_operator(self._X, self.e1, self.e2, C.row[keep], C.col[keep])[0]
        g = (self._gradient @ f).reshape(-1, 2)
        return g[:, 0] + 1j * g[:, 1]

    def log_map(self, source: int) -> np.ndarray:
        """(n, 2) the logarithmic map at vertex ``source``: the point of T_source (in its frame
        (e1, e2)) whose exponential is each vertex.

        As in Sec. 8.2 of the paper, the angle is that of the radial direction against the
        transport H of e1 from the source, log(x) = r R conj(H) / ‖R H‖. The radius r is the
        heat-method distance of the same element and R the direction of its gradient (a
        least-squares fit over the couplings of K), so that radius and direction come from
        one distance function. The paper diffuses the one-ring's outward vectors for R;
        measured here that skews R by 0.1–0.4 rad on Voronoi and concave polygons and
        at generic vertices of triangle meshes, where ∇r stays within 0.02–0.05. Near a
        boundary both r and R inherit the heat method's Neumann bias (isolines meet the
        boundary at right angles)."""
        s = int(self._sources([source])[0])
        n = self.mesh.n_vertices
        h0 = np.zeros(n, dtype=complex)
        h0[s] = 1.0  # e1 at the source
        H = self._solve_vector(self._mass * h0)
        if self._geodesics is None:
            self._geodesics = HeatGeodesics(self.mesh, self.element, t=self.t, **self.params)
        r = self._geodesics.distance([s])
        R = self._tangent_gradient(r)
        w = R * np.conj(H)
        w = np.where(np.abs(w) > 0, w / np.where(np.abs(w) > 0, np.abs(w), 1.0), 0.0)
        out = np.c_[r * w.real, r * w.imag]
        out[s] = 0.0
        return out


def transport_vector(mesh, source: int, vector, element="p1", t: float | None = None, **params) -> np.ndarray:
    """(n, 3) the tangent vector ``vector`` (3D) at vertex ``source`` transported to every
    vertex along shortest geodesics (:class:`VectorHeat`)."""
    return VectorHeat(mesh, element, t, **params).transport([source], [vector])


def log_map(mesh, source: int, element="p1", t: float | None = None, **params) -> np.ndarray:
    """(n, 2) the logarithmic map at vertex ``source`` in the frame ``tangent_frames`` gives
    it (:class:`VectorHeat`)."""
    return VectorHeat(mesh, element, t, **params).log_map(source)

"""Intrinsic Delaunay refinement with signposts: Sharp, Soliman & Crane 2019, *Navigating
intrinsic triangulations* (ACM TOG 38(4)), §3 (signpost data), §4 (tracing), §5.3
(Delaunay refinement after Chew 1993).

An intrinsic triangulation stores for every half-edge its length and its *signpost*: the
direction in which it leaves its tail vertex, an angle measured counter-clockwise in that
vertex's own frame. The frame of a vertex of the input mesh is its ring of input triangles
(angles summed around it, 0 ≤ φ < Θ_v, Θ_v its angle sum); the frame of an inserted vertex
is the plane of the input triangle it lies in (its host), angles measured from that
triangle's first edge. Flips and insertions give the new half-edges their signposts from
the layout of the triangles they cut (φ of a neighbour + the angle between them).

Refinement inserts the circumcentre of every triangle whose smallest angle is below
θ_min: a straight line from the triangle's barycentre is traced over the intrinsic
triangles to the triangle holding the circumcentre; when the line leaves through the
boundary, or the circumcentre lies in the diametral circle of a boundary edge of that
triangle, the boundary edge is split at its midpoint instead. Lawson flips restore the
Delaunay property after every insertion. The inserted point's place on the input surface
is found by tracing the same geodesic over the input triangles from a corner of its
triangle (§4): its host triangle and barycentric coordinates, so that every new vertex
has a 3D position and a linear interpolation from the input vertices.

Triangles with a corner at an input vertex of angle sum below 60° (sharp cones, sharp
boundary corners) are left alone, since no insertion can repair them (§5.3) and Chew's
algorithm terminates only without them; ``max_insertions`` bounds the rest.

The refinement is sequential (each insertion changes what the next one sees), so it runs
as one loop over Python lists; the arrays it returns are then used vectorized.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from polyfem.errors import ElementError

MAX_TRACE_STEPS = 100_000
SHARP = math.pi / 3  # input corners below this angle sum are not refined around (§5.3)


def _angle(ax, ay, bx, by) -> float:
    """Counter-clockwise angle from vector a to vector b, in [0, 2π)."""
    return math.atan2(ax * by - ay * bx, ax * bx + ay * by) % (2 * math.pi)


def _layout(l0: float, l1: float, l2: float):
    """Corners of a triangle with sides l0 = |01|, l1 = |12|, l2 = |20|: (0,0), (l0,0), (x,y)."""
    x = (l0 * l0 + l2 * l2 - l1 * l1) / (2 * l0)
    return 0.0, 0.0, l0, 0.0, x, math.sqrt(max(l2 * l2 - x * x, 0.0))


def _corner_angle(l_opp: float, la: float, lb: float) -> float:
    c = (la * la + lb * lb - l_opp * l_opp) / (2 * la * lb)
    return math.acos(max(-1.0, min(1.0, c)))


def _walk(corners, twin, start_t, px, py, dx, dy, r):
    """Trace a straight line over triangles laid out in the plane one by one.

    ``corners(t)`` gives triangle t's corners (x0, y0, x1, y1, x2, y2) counter-clockwise,
    ``twin`` the half-edge across each side (h = 3t + s from corner s to s + 1; −1 on the
    boundary). From point (px, py) of ``start_t`` along the unit direction (dx, dy) for the
    length r. Returns (t, x, y, dx, dy, boundary half-edge or −1): where the line ends, in
    that triangle's layout, with the direction there; or where it left through the boundary."""
    t = start_t
    for _ in range(MAX_TRACE_STEPS):
        c = corners(t)
        best, side = math.inf, -1
        for s in range(3):
            ax, ay = c[2 * s], c[2 * s + 1]
            bx, by = c[(2 * s + 2) % 6], c[(2 * s + 3) % 6]
            nx, ny = by - ay, -(bx - ax)  # outward normal (the triangle is on the left of a -> b)
            dn = dx * nx + dy * ny
            if dn <= 1e-15 * math.hypot(nx, ny):
                continue
            tau = max(((ax - px) * nx + (ay - py) * ny) / dn, 0.0)
            if tau < best:
                best, side = tau, s
        if side < 0 or best >= r:
            return t, px + r * dx, py + r * dy, dx, dy, -1
        qx, qy = px + best * dx, py + best * dy
        h = 3 * t + side
        g = twin[h]
        if g < 0:
            return t, qx, qy, dx, dy, h
        ax, ay = c[2 * side], c[2 * side + 1]
        bx, by = c[(2 * side + 2) % 6], c[(2 * side + 3) % 6]
        ex, ey = bx - ax, by - ay
        sig = ((qx - ax) * ex + (qy - ay) * ey) / (ex * ex + ey * ey)
        t2, s2 = divmod(g, 3)
        c2 = corners(t2)
        # the side runs B -> A in the neighbour: A' = corner s2 + 1, B' = corner s2
        a2x, a2y = c2[(2 * s2 + 2) % 6], c2[(2 * s2 + 3) % 6]
        b2x, b2y = c2[2 * s2], c2[2 * s2 + 1]
        fx, fy = b2x - a2x, b2y - a2y
        rot = math.atan2(fy, fx) - math.atan2(ey, ex)
        cr, sr = math.cos(rot), math.sin(rot)
        dx, dy = cr * dx - sr * dy, sr * dx + cr * dy
        px, py = a2x + sig * fx, a2y + sig * fy
        r -= best
        t = t2
    raise ElementError(f"idt refinement: a trace crossed more than {MAX_TRACE_STEPS} triangles")


def _bary(c, x, y):
    """Barycentric coordinates of (x, y) in the laid-out triangle c, clipped to the triangle."""
    x0, y0, x1, y1, x2, y2 = c
    det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    b1 = ((x - x0) * (y2 - y0) - (x2 - x0) * (y - y0)) / det
    b2 = ((x1 - x0) * (y - y0) - (x - x0) * (y1 - y0)) / det
    b = [max(1.0 - b1 - b2, 0.0), max(b1, 0.0), max(b2, 0.0)]
    s = b[0] + b[1] + b[2]
    return [v / s for v in b]


@dataclass
class Refined:
    """The refined triangulation: triangles (nt, 3) over n_input + n_new vertices, the
    length of every half-edge (3 nt,), twins; every new vertex's host input triangle and
    barycentric coordinates there (n_new, 3), and whether it lies on the boundary."""

    tris: np.ndarray
    length: np.ndarray
    twin: np.ndarray
    host: np.ndarray
    bary: np.ndarray
    on_boundary: np.ndarray
    skipped: int  # bad triangles left alone: a sharp input corner, or the insertion limit
    limited: bool  # the insertion limit was reached


class SignpostRefinement:
    """The mutable triangulation of the refinement (Python lists: one insertion at a time).

    ``input_tris`` (m, 3) with ``input_length``, ``input_twin`` are the input (fan)
    triangles over ``n_vertices`` vertices: the surface traced on, and the initial intrinsic
    triangulation (its signposts are the input's angular coordinates)."""

    def __init__(self, input_tris, input_length, input_twin, n_vertices):
        self.n0 = n_vertices
        # the input triangles, for tracing positions on the surface
        L = np.asarray(input_length, dtype=float).reshape(-1, 3)
        x2 = (L[:, 0] ** 2 + L[:, 2] ** 2 - L[:, 1] ** 2) / (2 * L[:, 0])
        y2 = np.sqrt(np.maximum(L[:, 2] ** 2 - x2**2, 0.0))
        z = np.zeros(len(L))
        self.in_corners = np.stack([z, z, L[:, 0], z, x2, y2], 1).tolist()
        self.in_twin = np.asarray(input_twin).tolist()
        self.in_tris = np.asarray(input_tris).tolist()
        self._input_frames(np.asarray(input_tris), L, np.asarray(input_twin), n_vertices)
        # the intrinsic triangulation
        self.V = np.asarray(input_tris).ravel().tolist()
        self.L = np.asarray(input_length, dtype=float).tolist()
        self.tw = np.asarray(input_twin).tolist()
        self.phi = self.in_phi.tolist()
        self.theta = self.in_theta.tolist()
        self.host: list[int] = []  # per new vertex
        self.bary: list[list[float]] = []
        self.bnd: list[bool] = []
        self.touched: set[int] = set()  # triangles changed by the last insertion
        # boundary half-edges: their input triangle (the start is the input itself)
        self.bface = [h // 3 if g < 0 else -1 for h, g in enumerate(self.tw)]

    # -- the input surface -------------------------------------------------------------
    def _input_frames(self, T, L, twin, n):
        """Angular coordinates of the input half-edges about their tails: φ from the ring's
        first corner (a boundary vertex: the corner after its boundary), Θ per vertex."""
        nt = len(T)
        a = np.stack([_np_angles(L[:, 1], L[:, 0], L[:, 2]), _np_angles(L[:, 2], L[:, 0], L[:, 1]),
                      _np_angles(L[:, 0], L[:, 1], L[:, 2])], 1).ravel()  # angle at the tail of h
        h = np.arange(3 * nt)
        tail = T.ravel()
        # pred(h): the corner before h counter-clockwise about its tail, across the edge h
        tw = np.maximum(twin, 0)
        pred = np.where(twin >= 0, 3 * (tw // 3) + (tw + 1) % 3, -1)
        theta = np.bincount(tail, a, minlength=n)
        counts = np.bincount(tail, minlength=n)
        boundary_start = twin < 0
        starts = np.bincount(tail[boundary_start], minlength=n)
        if (starts > 1).any():
            v = int(np.flatnonzero(starts > 1)[0])
            raise ElementError(f"element 'idt': refine needs a manifold mesh; vertex {v} is pinched")
        # a vertex's ring: a chain from its boundary half-edge, or a cycle cut before its
        # smallest half-edge
        first = np.full(n, 3 * nt)
        np.minimum.at(first, tail, h)
        root = first.copy()
        root[tail[boundary_start]] = h[boundary_start]
        pred = np.where(root[tail] == h, -1, pred)
        val = np.where(pred >= 0, a[np.maximum(pred, 0)], 0.0)
        ptr = pred.copy()
        for _ in range(int(np.ceil(np.log2(max(counts.max(), 1) + 1))) + 2):
            live = ptr >= 0
            val[live] += val[ptr[live]]
            ptr[live] = ptr[ptr[live]]
        if (ptr >= 0).any():  # a ring that never reaches its vertex's root: a second ring
            v = int(tail[np.flatnonzero(ptr >= 0)[0]])
            raise ElementError(f"element 'idt': refine needs a manifold mesh; vertex {v} is pinched")
        self.in_phi = val
        self.in_angle = a
        self.in_theta = theta
        self.in_boundary = np.zeros(n, dtype=bool)
        self.in_boundary[tail[boundary_start]] = True
        # per vertex its half-edges sorted by φ, for starting a trace
        order = np.lexsort((val, tail))
        self.ring_start = np.r_[0, np.cumsum(counts)].tolist()
        self.ring_h = h[order].tolist()
        self.ring_phi = val[order].tolist()

    # -- geometry of the intrinsic triangles --------------------------------------------
    def corners(self, t):
        return _layout(self.L[3 * t], self.L[3 * t + 1], self.L[3 * t + 2])

    def angles(self, t):
        l0, l1, l2 = self.L[3 * t], self.L[3 * t + 1], self.L[3 * t + 2]
        return _corner_angle(l1, l0, l2), _corner_angle(l2, l0, l1), _corner_angle(l0, l1, l2)

    def _position_in(self, v, f):
        """Vertex v's point in the layout of input triangle f (v a corner of f, or hosted
        by f, or on f's boundary edge)."""
        c = self.in_corners[f]
        if v < self.n0:
            s = self.in_tris[f].index(v)
            return c[2 * s], c[2 * s + 1]
        b = self.bary[v - self.n0]
        if self.host[v - self.n0] != f:
            raise ElementError("idt refinement: a boundary vertex is not on its boundary triangle")
        return b[0] * c[0] + b[1] * c[2] + b[2] * c[4], b[0] * c[1] + b[1] * c[3] + b[2] * c[5]

    # -- tracing on the input surface ---------------------------------------------------
    def locate(self, v, phi, r):
        """Trace from vertex v in direction φ (its frame) for the length r over the input
        triangles: (host triangle, barycentric coordinates, arrival direction angle in the
        host's frame)."""
        if v < self.n0:
            th = self.theta[v]
            phi = min(max(phi, 0.0), th) if self.in_boundary[v] else phi % th
            lo, hi = self.ring_start[v], self.ring_start[v + 1]
            k = lo
            for j in range(lo, hi):  # rings are short: a linear scan
                if self.ring_phi[j] <= phi:
                    k = j
            g = self.ring_h[k]
            t, s = divmod(g, 3)
            c = self.in_corners[t]
            ex, ey = c[(2 * s + 2) % 6] - c[2 * s], c[(2 * s + 3) % 6] - c[2 * s + 1]
            off = phi - self.ring_phi[k]
            base = math.atan2(ey, ex) + off
            px, py = c[2 * s], c[2 * s + 1]
        else:
            t = self.host[v - self.n0]
            px, py = self._position_in(v, t)
            base = phi
        dx, dy = math.cos(base), math.sin(base)
        t, x, y, dx, dy, _ = _walk(self.in_corners.__getitem__, self.in_twin, t, px, py, dx, dy, r)
        return t, _bary(self.in_corners[t], x, y), math.atan2(-dy, -dx)

    # -- local operations ---------------------------------------------------------------
    def _set_twin(self, a, b):
        self.tw[a] = b
        if b >= 0:
            self.tw[b] = a

    def _new_triangle(self) -> int:
        t = len(self.V) // 3
        self.V += [0, 0, 0]
        self.L += [0.0, 0.0, 0.0]
        self.tw += [-1, -1, -1]
        self.phi += [0.0, 0.0, 0.0]
        self.bface += [-1, -1, -1]
        return t

    def _copy_half(self, dst, src, tail):
        """Half-edge data of src into slot dst (its tail, length, signpost, boundary face)."""
        self.V[dst] = tail
        self.L[dst] = self.L[src]
        self.phi[dst] = self.phi[src]
        self.bface[dst] = self.bface[src]

    def _cot_opposite(self, h) -> float:
        """cot of the angle opposite half-edge h in its triangle."""
        t, s = divmod(h, 3)
        c = self.L[h]
        a, b = self.L[3 * t + (s + 1) % 3], self.L[3 * t + (s + 2) % 3]
        p = 0.5 * (a + b + c)
        area = math.sqrt(max(p * (p - a) * (p - b) * (p - c), 1e-300))
        return (a * a + b * b - c * c) / (4 * area)

    def delaunay(self, h) -> bool:
        """The edge h is Delaunay: the angles opposite it sum to at most π (cot α + cot β ≥ 0)."""
        g = self.tw[h]
        if g < 0:
            return True
        ca, cb = self._cot_opposite(h), self._cot_opposite(g)
        return ca + cb >= -1e-12 * (abs(ca) + abs(cb) + 1.0)

    def flip(self, h):
        """Flip the interior edge h = i -> j of (i, j, k), twin j -> i of (j, i, l), to k l."""
        g = self.tw[h]
        t1, a = divmod(h, 3)
        t2, b = divmod(g, 3)
        h1, h2 = 3 * t1 + (a + 1) % 3, 3 * t1 + (a + 2) % 3  # j -> k, k -> i
        g1, g2 = 3 * t2 + (b + 1) % 3, 3 * t2 + (b + 2) % 3  # i -> l, l -> j
        k, l = self.V[h2], self.V[g2]
        Lij, Ljk, Lki, Lil, Llj = self.L[h], self.L[h1], self.L[h2], self.L[g1], self.L[g2]
        kx = (Lij**2 + Lki**2 - Ljk**2) / (2 * Lij)
        ky = math.sqrt(max(Lki**2 - kx**2, 0.0))
        lx = (Lij**2 + Lil**2 - Llj**2) / (2 * Lij)
        ly = -math.sqrt(max(Lil**2 - lx**2, 0.0))
        Lkl = math.hypot(kx - lx, ky - ly)
        # angles at k in (k, i, l) and at l in (l, j, k)
        ang_k = _angle(-kx, -ky, lx - kx, ly - ky)
        ang_l = _angle(Lij - lx, -ly, kx - lx, ky - ly)
        old = {x: (self.V[x], self.L[x], self.phi[x], self.bface[x], self.tw[x]) for x in (h1, h2, g1, g2)}
        n1, n2 = 3 * t1, 3 * t2
        new_of = {h2: n1, g1: n1 + 1, g2: n2, h1: n2 + 1}
        for o, nslot in new_of.items():
            v, ln, ph, bf, _ = old[o]
            self.V[nslot], self.L[nslot], self.phi[nslot], self.bface[nslot] = v, ln, ph, bf
        for o, nslot in new_of.items():
            tw = old[o][4]
            tw = new_of.get(tw, tw)
            self._set_twin(nslot, tw)
        self.V[n1 + 2], self.L[n1 + 2], self.bface[n1 + 2] = l, Lkl, -1
        self.V[n2 + 2], self.L[n2 + 2], self.bface[n2 + 2] = k, Lkl, -1
        self.phi[n2 + 2] = self.phi[n1] + ang_k  # k -> l after k -> i
        self.phi[n1 + 2] = self.phi[n2] + ang_l  # l -> k after l -> j
        self._set_twin(n1 + 2, n2 + 2)
        return n1, n2

    def restore_delaunay(self, edges):
        """Lawson flips from the half-edges ``edges`` (the link of an inserted vertex)."""
        stack = list(edges)
        count = 0
        touched = self.touched
        while stack:
            h = stack.pop()
            if self.tw[h] < 0 or self.delaunay(h):
                continue
            n1, n2 = self.flip(h)
            touched.add(n1 // 3)
            touched.add(n2 // 3)
            count += 1
            if count > 100_000:
                raise ElementError("idt refinement: no Delaunay triangulation after 100000 flips")
            # the two outer edges of each new triangle away from the new edge
            stack += [n1, n1 + 1, n2, n2 + 1]

    def _new_vertex(self, host, bary, theta, on_boundary) -> int:
        self.host.append(host)
        self.bary.append(bary)
        self.bnd.append(on_boundary)
        self.theta.append(theta)
        return self.n0 + len(self.host) - 1

    def insert(self, t, b):
        """Insert a vertex at barycentric b of intrinsic triangle t (1 -> 3 triangles)."""
        P = self.corners(t)
        qx = b[0] * P[0] + b[1] * P[2] + b[2] * P[4]
        qy = b[0] * P[1] + b[1] * P[3] + b[2] * P[5]
        h0, h1, h2 = 3 * t, 3 * t + 1, 3 * t + 2
        va, vb, vc = self.V[h0], self.V[h1], self.V[h2]
        la = math.hypot(qx - P[0], qy - P[1])
        lb = math.hypot(qx - P[2], qy - P[3])
        lc = math.hypot(qx - P[4], qy - P[5])
        # where the point is on the surface: traced from the nearest corner
        s = min(range(3), key=lambda i: (la, lb, lc)[i])
        cx, cy = P[2 * s], P[2 * s + 1]
        ex, ey = P[(2 * s + 2) % 6] - cx, P[(2 * s + 3) % 6] - cy
        phi_s = self.phi[3 * t + s] + _angle(ex, ey, qx - cx, qy - cy)
        host, bary, back = self.locate(self.V[3 * t + s], phi_s, (la, lb, lc)[s])
        p = self._new_vertex(host, bary, 2 * math.pi, False)
        # signposts at p: back towards corner s, then counter-clockwise
        ang_p = [_angle(P[2 * i] - qx, P[2 * i + 1] - qy, P[(2 * i + 2) % 6] - qx, P[(2 * i + 3) % 6] - qy)
                 for i in range(3)]  # at p from corner i to corner i + 1
        phi_p = [0.0, 0.0, 0.0]
        phi_p[s] = back
        for i in (s + 1, s + 2):
            phi_p[i % 3] = phi_p[(i - 1) % 3] + ang_p[(i - 1) % 3]
        ang_c = [_angle(P[(2 * i + 2) % 6] - P[2 * i], P[(2 * i + 3) % 6] - P[2 * i + 1], qx - P[2 * i],
                        qy - P[2 * i + 1]) for i in range(3)]  # at corner i from its edge to p
        phi_c = [self.phi[h0] + ang_c[0], self.phi[h1] + ang_c[1], self.phi[h2] + ang_c[2]]
        u = self._new_triangle()
        w = self._new_triangle()
        lens = (la, lb, lc)
        # t = (a, b, p), u = (b, c, p), w = (c, a, p)
        tw1, tw2 = self.tw[h1], self.tw[h2]
        for tri, (x, y), src in ((u, (vb, vc), h1), (w, (vc, va), h2)):
            self._copy_half(3 * tri, src, x)
        self._set_twin(3 * u, tw1)
        self._set_twin(3 * w, tw2)
        corners_of = {t: (0, 1), u: (1, 2), w: (2, 0)}
        for tri, (i, j) in corners_of.items():
            # slot 1: corner j -> p; slot 2: p -> corner i
            self.V[3 * tri + 1], self.L[3 * tri + 1], self.phi[3 * tri + 1], self.bface[3 * tri + 1] = \
                (va, vb, vc)[j], lens[j], phi_c[j], -1
            self.V[3 * tri + 2], self.L[3 * tri + 2], self.phi[3 * tri + 2], self.bface[3 * tri + 2] = \
                p, lens[i], phi_p[i], -1
        self._set_twin(3 * t + 1, 3 * u + 2)
        self._set_twin(3 * u + 1, 3 * w + 2)
        self._set_twin(3 * w + 1, 3 * t + 2)
        self.touched.update((t, u, w))
        self.restore_delaunay([3 * t, 3 * u, 3 * w])
        return p

    def split_boundary(self, h):
        """Split the boundary half-edge h = a -> b of (a, b, c) at its midpoint."""
        t, s = divmod(h, 3)
        hb, hc = 3 * t + (s + 1) % 3, 3 * t + (s + 2) % 3  # b -> c, c -> a
        a, b, c = self.V[h], self.V[hb], self.V[hc]
        P = self.corners(t)
        # the layout with corner s first
        ax, ay = P[2 * s], P[2 * s + 1]
        bx, by = P[(2 * s + 2) % 6], P[(2 * s + 3) % 6]
        cx, cy = P[(2 * s + 4) % 6], P[(2 * s + 5) % 6]
        qx, qy = 0.5 * (ax + bx), 0.5 * (ay + by)
        f = self.bface[h]
        pa, pb = self._position_in(a, f), self._position_in(b, f)
        bary = _bary(self.in_corners[f], 0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]))
        p = self._new_vertex(f, bary, math.pi, True)
        half = 0.5 * self.L[h]
        lc = math.hypot(qx - cx, qy - cy)
        phi_pb = math.atan2(pb[1] - pa[1], pb[0] - pa[0])  # along the boundary, in f's frame
        ang_p = _angle(bx - qx, by - qy, cx - qx, cy - qy)  # at p from b to c
        phi_cp = self.phi[hc] + _angle(ax - cx, ay - cy, qx - cx, qy - cy)  # c -> p after c -> a
        u = self._new_triangle()
        # t = (a, p, c): slot s: a -> p, s+1: p -> c, s+2: c -> a (unchanged)
        # u = (p, b, c): 0: p -> b, 1: b -> c (moved), 2: c -> p
        tw_b = self.tw[hb]
        self._copy_half(3 * u + 1, hb, b)
        self._set_twin(3 * u + 1, tw_b)
        self.V[3 * u], self.L[3 * u], self.phi[3 * u], self.bface[3 * u] = p, half, phi_pb, f
        self.tw[3 * u] = -1
        self.V[3 * u + 2], self.L[3 * u + 2], self.phi[3 * u + 2], self.bface[3 * u + 2] = c, lc, phi_cp, -1
        self.L[h] = half  # a -> p keeps a's signpost and the boundary face
        self.V[hb], self.L[hb], self.phi[hb], self.bface[hb] = p, lc, phi_pb + ang_p, -1
        self._set_twin(hb, 3 * u + 2)
        self.touched.update((t, u))
        self.restore_delaunay([hc, 3 * u + 1])
        return p

    # -- refinement ---------------------------------------------------------------------
    def refine(self, min_angle: float, max_insertions: int) -> tuple[int, bool]:
        """Chew-style refinement until no triangle (away from sharp input corners) has an
        angle below ``min_angle`` (radians); returns (triangles skipped, limit reached)."""
        queue = list(range(len(self.V) // 3))
        inserted, skipped, limited = 0, set(), False
        while queue:
            t = queue.pop()
            ang = self.angles(t)
            if min(ang) >= min_angle:
                continue
            vs = [self.V[3 * t + i] for i in range(3)]
            if any(v < self.n0 and self.theta[v] < SHARP for v in vs):
                skipped.add(t)
                continue
            if inserted >= max_insertions:
                limited = True
                skipped.add(t)
                continue
            P = self.corners(t)
            # circumcentre and barycentre in t's layout
            x1, x2, y2 = P[2], P[4], P[5]
            ccx = 0.5 * x1
            ccy = (x2 * x2 + y2 * y2 - x1 * x2) / (2 * y2)
            gx, gy = (x1 + x2) / 3.0, y2 / 3.0
            dx, dy = ccx - gx, ccy - gy
            dist = math.hypot(dx, dy)
            if dist < 1e-300:
                loc_t, lx, ly, hit = t, gx, gy, -1
            else:
                loc_t, lx, ly, _, _, hit = _walk(self.corners, self.tw, t, gx, gy, dx / dist, dy / dist, dist)
            if hit < 0:
                hit = self._encroached(loc_t, lx, ly)
            self.touched = set()
            if hit >= 0:
                self.split_boundary(hit)
            else:
                b = _bary(self.corners(loc_t), lx, ly)
                eps = 1e-4  # keep the point off the sides (the flips then remove the sliver)
                b = [max(v, eps) for v in b]
                sb = sum(b)
                self.insert(loc_t, [v / sb for v in b])
            inserted += 1
            queue += list(self.touched)
            queue.append(t)
        return len(skipped), limited

    def _encroached(self, t0, qx, qy, depth: int = 3) -> int:
        """A boundary half-edge whose diametral circle holds the point (qx, qy) of triangle
        t0's layout (Ruppert: such an edge is split instead), searched over the triangles
        within ``depth`` steps of t0, each unfolded into t0's plane; −1 if none."""
        seen = {t0}
        frontier = [(t0, self.corners(t0))]
        for _ in range(depth):
            nxt = []
            for t, c in frontier:
                for sd in range(3):
                    h = 3 * t + sd
                    ax, ay = c[2 * sd], c[2 * sd + 1]
                    bx, by = c[(2 * sd + 2) % 6], c[(2 * sd + 3) % 6]
                    g = self.tw[h]
                    if g < 0:
                        if math.hypot(qx - 0.5 * (ax + bx), qy - 0.5 * (ay + by)) < 0.5 * self.L[h]:
                            return h
                        continue
                    u, s2 = divmod(g, 3)
                    if u in seen:
                        continue
                    seen.add(u)
                    # u laid out so that its side s2 (b -> a) lies on ours
                    d = self.corners(u)
                    a2x, a2y = d[(2 * s2 + 2) % 6], d[(2 * s2 + 3) % 6]
                    b2x, b2y = d[2 * s2], d[2 * s2 + 1]
                    rot = math.atan2(ay - by, ax - bx) - math.atan2(a2y - b2y, a2x - b2x)
                    cr, sr = math.cos(rot), math.sin(rot)
                    out = []
                    for i in range(3):
                        x, y = d[2 * i] - b2x, d[2 * i + 1] - b2y
                        out += [bx + cr * x - sr * y, by + sr * x + cr * y]
                    nxt.append((u, out))
            frontier = nxt
        return -1

    def result(self, skipped, limited) -> Refined:
        nt = len(self.V) // 3
        return Refined(np.array(self.V, dtype=np.int64).reshape(nt, 3), np.array(self.L), np.array(self.tw, dtype=np.int64),
                       np.array(self.host, dtype=np.int64), np.array(self.bary, dtype=float).reshape(-1, 3),
                       np.array(self.bnd, dtype=bool), skipped, limited)


def _np_angles(opp, a, b):
    return np.arccos(np.clip((a**2 + b**2 - opp**2) / (2 * a * b), -1.0, 1.0))


def refine_intrinsic(tris, length, twin, n_vertices, min_angle_deg: float, max_insertions: int) -> Refined:
    """Flip the input triangulation to intrinsic Delaunay, then refine it (module docs)."""
    r = SignpostRefinement(tris, length, twin, n_vertices)
    # the flips start from the edges that are not Delaunay (found at once on arrays)
    L = np.asarray(length, dtype=float).reshape(-1, 3)
    a, b, c = L[:, 0], L[:, 1], L[:, 2]
    p = 0.5 * (a + b + c)
    area = np.sqrt(np.maximum(p * (p - a) * (p - b) * (p - c), 1e-300))
    cot = (np.stack([b**2 + c**2 - a**2, c**2 + a**2 - b**2, a**2 + b**2 - c**2], 1) / (4 * area[:, None])).ravel()
    tw = np.asarray(twin)
    inner = np.flatnonzero(tw >= 0)
    bad = inner[cot[inner] + cot[tw[inner]] < 0]
    r.restore_delaunay(bad.tolist())
    skipped, limited = r.refine(math.radians(min_angle_deg), max_insertions)
    return r.result(skipped, limited)

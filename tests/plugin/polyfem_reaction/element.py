"""An element family from outside polyfem: the P1 triangle under another name (a real
family would implement ``layout`` and ``local_batches``, see polyfem.elements.base)."""

from polyfem.elements import P1Triangles


class P1Copy(P1Triangles):
    name = "p1_copy"
    paper = "Courant (1943), as polyfem's p1"

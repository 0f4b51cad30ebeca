"""Error types of polyfem.

Every error a user can provoke with bad input derives from :class:`PolyfemError`, so a
caller (and the CLI) can catch one type and print a short message.
"""


class PolyfemError(Exception):
    """Base class of every error polyfem raises on bad input."""


class MeshError(PolyfemError):
    """A mesh (file or arrays) is malformed: names the file, the face/cell and the defect."""


class ElementError(PolyfemError):
    """Unknown element, unknown parameter, or an unsupported mesh-kind/operator pair."""


class CaseError(PolyfemError):
    """A YAML case is invalid: names the key path and what was expected."""


class SolverError(PolyfemError):
    """A linear system could not be solved (singular, not converged, unknown method)."""


class ExpressionError(CaseError):
    """A symbolic expression (exact solution, boundary value, selection) is invalid."""


class OutputError(PolyfemError):
    """The output folder cannot be used or written (names the folder or file and the cause)."""

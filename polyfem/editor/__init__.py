"""``polyfem edit``: interactive Laplacian editing in the browser.

:class:`~polyfem.editor.session.EditSession` holds the surface, the selection and the
:class:`~polyfem.geometry.editing.LaplacianEditor`; :func:`~polyfem.editor.server.make_server`
serves the page (WebGL) and its API on 127.0.0.1.
"""

from polyfem.editor.session import EditSession, read_selection
from polyfem.editor.server import make_server, url

__all__ = ["EditSession", "read_selection", "make_server", "url"]

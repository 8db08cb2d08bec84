"""``resetshape serve`` from Python: the interactive designer on a thread of this process."""

from __future__ import annotations

from typing import Optional

from . import _resetshape as _rs
from ._jobs import _problem
from ._problem import Problem


class Designer:
    """A running designer (``resetshape serve``): open :attr:`url` in a browser (it carries
    the access token); :meth:`shutdown` stops the server and frees the port. Usable as a
    context manager (``with resetshape.serve(p) as d: ...``)."""

    __slots__ = ("_server",)

    def __init__(self, server: "_rs.Designer"):
        self._server = server

    @property
    def url(self) -> str:
        """``http://127.0.0.1:PORT/?token=TOKEN``, the line ``resetshape serve`` prints."""
        return self._server.url

    @property
    def running(self) -> bool:
        """Whether the server still runs."""
        return self._server.running

    def shutdown(self) -> None:
        """Stops the server (jobs running finish first); a second call does nothing."""
        self._server.shutdown()

    def __enter__(self) -> "Designer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    def __repr__(self) -> str:
        state = "running" if self.running else "stopped"
        return f"Designer({self.url!r}, {state})"

    def _repr_html_(self) -> str:
        # A notebook shows the link to open.
        return f'<a href="{self.url}" target="_blank">resetshape designer</a>'


def serve(problem: Optional[Problem] = None, *, port: int = 0) -> Designer:
    """The designer of ``resetshape serve`` on ``problem`` (default:
    :meth:`Problem.p621`), listening on 127.0.0.1:``port`` (0 picks a free one) on a thread
    of this process, with the same page, jobs, token and file rules as the command; files
    the problem names (e.g. an FRF from :meth:`Problem.with_plant`) may be read, others
    only once uploaded through the page.

    >>> import resetshape
    >>> d = resetshape.serve(resetshape.Problem.p621())
    >>> d.url.startswith("http://127.0.0.1:")
    True
    >>> d.shutdown()
    """
    p = _problem(problem)
    return Designer(_rs.serve(*p._args(), int(port)))

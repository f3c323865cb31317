"""The one error a stored resource (a DEM, a basemap) raises for input it cannot take.

An upload that is not usable, or a request the resource cannot answer: the message says why,
``loc`` names the request's field, and the API turns it into a 422 naming that field
(``gpso.api.errors.refused``) without touching what is already stored.
"""

from __future__ import annotations

__all__ = ["Refused"]


class Refused(ValueError):
    """Input refused: ``str(self)`` says why, ``loc`` names the field (``file`` by default)."""

    def __init__(self, message: str, loc: str = "file") -> None:
        super().__init__(message)
        self.loc = loc

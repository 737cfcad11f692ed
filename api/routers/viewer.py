"""``GET /``: the viewer page — a scene's points coloured by primitive, with affordance tags.

The page (``api/static/``) is plain HTML, CSS and JavaScript shipped with the package: it loads
no network assets and talks to the ``/v1`` routes of the server that serves it. Only the files
listed in :data:`ASSETS` are served, by name, so no request path reaches the file system.
"""

from __future__ import annotations

from importlib import resources

from fastapi import APIRouter
from fastapi.responses import Response

from ..problems import Problem

ASSETS = {
    "index.html": "text/html; charset=utf-8",
    "viewer.js": "text/javascript; charset=utf-8",
    "viewer.css": "text/css; charset=utf-8",
}
"""The viewer's files and their media types."""

router = APIRouter(tags=["viewer"])


def _asset(name: str) -> Response:
    if name not in ASSETS:
        raise Problem(404, "Not found", f"no viewer asset {name!r}")
    body = resources.files("afford.api").joinpath("static", name).read_bytes()
    return Response(body, media_type=ASSETS[name], headers={"Cache-Control": "no-cache"})


@router.get("/", include_in_schema=False)
def viewer_page() -> Response:
    """The viewer page."""
    return _asset("index.html")


@router.get("/static/{name}", include_in_schema=False)
def viewer_asset(name: str) -> Response:
    """A file of the viewer page (``viewer.js``, ``viewer.css``)."""
    return _asset(name)

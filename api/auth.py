"""Bearer-token access: writes need the token, reads too unless ``--public-read``.

No token → 401 (with ``WWW-Authenticate: Bearer``); a wrong token → 403. Tokens are compared
in constant time (`hmac.compare_digest`).
"""

from __future__ import annotations

import hmac
from typing import Annotated, Any

from fastapi import Depends, Request

from .problems import Problem


def refusal(settings: Any, header: str, *, write: bool) -> Problem | None:
    """The 401/403 problem for a request with this ``Authorization`` header ("" when absent),
    or None when it may go on: the one decision of `require_read`, `require_write` and
    `afford.api.fast_read`."""
    if not write and settings.public_read:
        return None
    scheme, _, value = header.partition(" ")
    if not header or scheme.lower() != "bearer" or not value.strip():
        return Problem(
            401,
            "Unauthorized",
            "this request needs 'Authorization: Bearer <token>'"
            + ("" if write else " (the server was started without --public-read)"),
            headers={"WWW-Authenticate": 'Bearer realm="afford"'},
        )
    token = settings.token
    if token is None:
        return Problem(
            403,
            "Forbidden",
            "this server has no token configured (start it with --token-file or AFFORD_TOKEN), "
            "so it accepts no writes",
        )
    if not hmac.compare_digest(value.strip().encode(), token.encode()):
        return Problem(403, "Forbidden", "the bearer token is not this server's token")
    return None


def _check(request: Request, *, write: bool) -> None:
    problem = refusal(
        request.app.state.settings, request.headers.get("authorization", ""), write=write
    )
    if problem is not None:
        raise problem


async def require_read(request: Request) -> None:
    """Dependency of every read route (``async``: it only reads memory, so FastAPI runs it on
    the event loop instead of handing it to its thread pool)."""
    _check(request, write=False)


async def require_write(request: Request) -> None:
    """Dependency of every write route (``async``, as `require_read`)."""
    _check(request, write=True)


Reader = Annotated[None, Depends(require_read)]
Writer = Annotated[None, Depends(require_write)]

"""Schemathesis against ``/openapi.json``: generated requests to every operation (bounded
examples, authorised, on a seeded database) never get a server error.

Driven through hypothesis directly (``operation.as_strategy()``): schemathesis' pytest plugin
does not load under this pytest version.
"""

from __future__ import annotations

import dataclasses

import schemathesis
from afford.api import create_app
from api_helpers import AUTH, seed_database
from hypothesis import HealthCheck, given
from hypothesis import settings as hsettings

EXAMPLES = 8


def test_no_server_error(settings, db_url: str) -> None:
    seed_database(db_url)
    app = create_app(dataclasses.replace(settings, max_upload_bytes=1 << 20))
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    seen: list[str] = []
    try:
        for result in schema.get_all_operations():
            operation = result.ok()
            seen.append(f"{operation.method.upper()} {operation.path}")

            @given(case=operation.as_strategy())
            @hsettings(
                max_examples=EXAMPLES,
                deadline=None,
                derandomize=True,
                database=None,
                suppress_health_check=list(HealthCheck),
            )
            def check(case) -> None:
                response = case.call(headers=AUTH)
                where = f"{case.method} {case.formatted_path}"
                assert response.status_code < 500, f"{where}: {response.text[:500]}"
                assert "Traceback" not in response.text, where
                if response.status_code >= 400:
                    ctype = response.headers.get("content-type", [""])
                    ctype = ctype[0] if isinstance(ctype, list) else ctype  # a list per header
                    assert ctype == "application/problem+json", f"{where}: {ctype}"

            check()
    finally:
        from schemathesis.python.asgi import shutdown_lifespans

        shutdown_lifespans()
    assert "POST /v1/hypotheses/{hypothesis_id}/validations" in seen
    assert len(seen) >= 12

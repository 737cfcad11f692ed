"""afford.api: the HTTP service (FastAPI) over the same functions the CLI calls.

Not implemented yet: no open issue covers this stage so far. ``afford.extract.run_extract`` is
the function the service will call.
"""

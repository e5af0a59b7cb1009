"""Orchestration between the database and the numerical core: no SQL in routes, no HTTP here."""

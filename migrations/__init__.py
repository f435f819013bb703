"""Alembic environment and versions of the Gyre database (shipped with the package)."""

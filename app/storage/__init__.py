"""Persistence: SQLAlchemy models, engine set-up, migrations, the recorder thread and queries."""

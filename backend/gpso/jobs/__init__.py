"""Plan jobs: the store (SQLAlchemy) and the runners that execute them in worker processes."""

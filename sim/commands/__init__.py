"""Command implementations that need the body or ground truth (dispatched by mhmap.cli)."""

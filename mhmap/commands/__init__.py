"""Command implementations that run on the brain alone."""

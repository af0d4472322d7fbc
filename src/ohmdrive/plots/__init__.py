"""Figures. Only the CLI and the report layer import this package; the core never does."""

"""Interfaces to other tools' file formats (optional extras; the core never imports them)."""

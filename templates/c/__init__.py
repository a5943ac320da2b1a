"""Jinja templates of the generated C (package data)."""

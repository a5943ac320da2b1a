"""Jinja templates of the CasADi bridge (package data)."""

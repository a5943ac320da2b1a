"""The C backend: every C spelling (names, reads, stores, checks, the solver, defaults)."""

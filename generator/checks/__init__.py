"""Oracles: numeric references written another way (numpy Newton-Euler, Pinocchio, a Python
twin of the simulator).  Imported by tests, compare and bench; never by the product."""

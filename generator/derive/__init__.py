"""Symbolic models of a robot description: the derivations of the equations of motion."""

"""Boundaries: slit walls with their ghosts, Lees-Edwards shear, body forces."""

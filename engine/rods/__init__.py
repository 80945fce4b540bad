"""Squirmer rods: shape, squirmer slip, steric WCA, rigid-body MD, placement, fluid coupling."""

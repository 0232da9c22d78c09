"""Toe-joint stiffness from hybrid trajectory optimisation of planar walkers."""

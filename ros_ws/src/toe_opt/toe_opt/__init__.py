"""Toe-joint stiffness from hybrid trajectory optimisation of planar walkers."""
import os

# MUMPS through OpenMP on these small sparse KKT systems runs about twice as slow with more
# than one thread (measured: 57 vs 27 ms per IPOPT iteration, 7-link, 11 points per domain).
# Must be set before casadi loads its solvers; an explicit user setting wins.
os.environ.setdefault('OMP_NUM_THREADS', '1')

"""Independent physics checks of a solution (forward simulation, momentum and energy balance)."""

"""Device tuning on top of solutions: the spring curve J(k), subject sweeps, stiffness schedules."""

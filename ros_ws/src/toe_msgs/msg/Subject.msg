# Anthropometry of the walker being tuned (SI units).
float64 height_m   # standing height [m]
float64 mass_kg    # body mass [kg]

# A buildable toe spring from the device catalogue.
string name                  # catalogue name, e.g. "3.5T"
float64 thickness_m          # spring plate thickness [m] (0 if not applicable)
float64 stiffness            # measured stiffness [N*m/rad]

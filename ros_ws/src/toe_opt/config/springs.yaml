# Buildable toe springs: cantilever spring plates of the study's prosthetic foot
# (paper: 2T -> 0.56, 3.5T -> 0.98, 5T -> 1.4 Nm/deg, measured). "T" is the plate thickness
# in millimetres. Stiffness here in Nm/deg as measured; the node converts to N*m/rad.
springs:
  - {name: 2T, thickness_m: 0.002, stiffness_nm_per_deg: 0.56}
  - {name: 3.5T, thickness_m: 0.0035, stiffness_nm_per_deg: 0.98}
  - {name: 5T, thickness_m: 0.005, stiffness_nm_per_deg: 1.4}

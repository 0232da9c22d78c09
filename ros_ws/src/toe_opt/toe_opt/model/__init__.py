"""The walker models: body segments, planar multibody dynamics, contact sequences, toe models, URDF export, stiffness units."""

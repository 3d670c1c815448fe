"""The models layer: the spline, trajectories and their samples, arms, URDF files, dynamics, Cartesian paths."""

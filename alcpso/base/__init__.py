"""The base layer: errors, shipped files, writing outputs whole, compiled casadi functions."""

"""Vehicle parameters, forces and the equations of motion (planar, general, sympy-derived)."""

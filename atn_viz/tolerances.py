"""Tolerances used by the validator and the tests, in one documented place.

Each value is in the unit its name says; see docs/geometry.md ("Validation") for the origin.
"""

#: max |R Rᵀ − I| a frame may show (validator limit).
ORTHONORMALITY_LIMIT = 1e-9
#: max |det R − 1| a frame may show (validator limit).
DETERMINANT_LIMIT = 1e-9
#: analytic layouts must reach this (docs/geometry.md, "Accuracy").
ANALYTIC_FRAME_ERROR = 1e-12
#: joint limits of the validator.
POSITION_CONTINUITY_M = 1e-6
TANGENT_CONTINUITY_RAD = 1e-6
CURVATURE_CONTINUITY_1PM = 1e-6
#: below this curvature the Frenet frame is undefined.
FRENET_MIN_CURVATURE_1PM = 1e-9
#: the validator samples at this spacing (and at every joint, both sides).
VALIDATION_STEP_M = 0.25
#: the s ↔ u map and spiral positions are exact to this.
ARC_LENGTH_M = 1e-9
#: the 100-point table's curvature must be within this of the circle's.
TABLE_CURVATURE_1PM = 1e-8
#: the Euler spiral's curvature must equal π A s within this.
SPIRAL_CURVATURE_1PM = 1e-10
#: central differences with step h = 1e-3 m: truncation h²/6 |R'''| ~ 1e-9, rounding ε/h ~ 1e-13.
FINITE_DIFFERENCE_STEP_M = 1e-3
FINITE_DIFFERENCE_FIRST = 1e-8
FINITE_DIFFERENCE_SECOND = 1e-7
#: s(u(s)) round trip of the arc-length map, metres.
ROUND_TRIP_M = 1e-9
#: `atn-viz fit`: every point this close to the fitted alignment unless told (a survey's mm).
FIT_TOLERANCE_M = 1e-4

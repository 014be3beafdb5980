"""The non-SI units met at the edges (source files, JSBSim, MAVLink), each in SI, exact by definition.

Inside the package everything is SI; a value in a foreign unit is multiplied by its unit on the way in
(`elevation_ft * FT` [m]) and divided by it on the way out (`speed / FT` [ft/s]).
"""

FT = 0.3048  # [m] international foot
INCH = 0.0254  # [m]
KT = 1852.0 / 3600.0  # [m/s] knot: one nautical mile (1852 m) per hour
LB = 0.45359237  # [kg] avoirdupois pound (mass); JSBSim's weight in lbf on standard gravity is the mass in lb
G0 = 9.80665  # [m/s²] standard gravity
LBF = LB * G0  # [N] pound-force (= 4.4482216152605)

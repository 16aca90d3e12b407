"""Commented starter files for ``gearsym init``: topologies (docs/topology-format.md) and a
vehicle (docs/vehicle-format.md).

Each starter is a complete, valid file (a topology passes ``gearsym check``, the vehicle is
read by ``--vehicle``) that a user edits into their own; the comments say what every key
means.
"""

from __future__ import annotations

PLANETARY = '''\
# A two-speed planetary gearbox, a starting point for your own (gearsym init --kind planetary).
# The format: docs/topology-format.md. Check it with `gearsym ratios FILE` and
# `gearsym check FILE --shift 1:2 --speed 40 --accel 1.0`.
#
# The motor drives the sun; the carrier drives the output. Gear 1 holds the ring with the
# brake B1 (ratio 1 + beta); gear 2 locks the sun to the carrier with the clutch C2 (ratio 1).

name = "my-two-speed"                  # letters, digits, '_' and '-'; starts with a letter
title = "Two-speed planetary gearbox"  # free text
final_drive = "i_fd"                   # output-shaft speed / wheel speed (default 1)

[parameters]          # every symbol used below, with its default value (SI units)
I_m = 0.3             # motor rotor and sun, kg m^2
I_out = 0.05          # carrier and output shaft, kg m^2
I_r = 0.03            # ring, kg m^2
c_m = 0.02            # viscous damping of the input, N m s/rad
c_o = 0.04            # viscous damping of the output, N m s/rad
beta = 2.2            # ring/sun tooth ratio
i_fd = 6.0            # final drive

[shafts]              # rigid shafts: inertia and damping are expressions (default 0)
input  = { inertia = "I_m",   damping = "c_m", role = "input" }   # exactly one input
output = { inertia = "I_out", damping = "c_o", role = "output" }  # exactly one output
ring   = { inertia = "I_r" }

[[planetary]]         # omega_sun + beta omega_ring = (1 + beta) omega_carrier
name = "P1"
sun = "input"
ring = "ring"         # a member that never turns may name "housing" instead of a shaft
carrier = "output"
ratio = "beta"        # or: teeth = { sun = 30, ring = 66 }

[elements]            # slip = omega_a - omega_b; torque -T on a, +T on b
B1 = { kind = "brake", shaft = "ring" }                # holds the ring to the housing
C2 = { kind = "clutch", a = "input", b = "output" }    # locks sun and carrier together

[gears]               # the elements each gear engages
1 = ["B1"]
2 = ["C2"]
'''

PARALLEL = '''\
# A two-speed parallel-shaft dual-clutch gearbox, a starting point for your own
# (gearsym init --kind parallel). The format: docs/topology-format.md. Check it with
# `gearsym ratios FILE` and `gearsym check FILE --shift 1:2 --speed 40 --accel 1.0`.
#
# Each clutch joins the motor to one gear path; each path meshes with the output shaft.

name = "my-dual-clutch"                 # letters, digits, '_' and '-'; starts with a letter
title = "Two-speed dual-clutch gearbox"  # free text
final_drive = 1                         # output-shaft speed / wheel speed (default 1)

[parameters]          # every symbol used below, with its default value (SI units)
I_m = 0.3             # motor rotor and clutch drums, kg m^2
I_out = 0.05          # output shaft, kg m^2
c_m = 0.02            # viscous damping of the input, N m s/rad
c_o = 0.04            # viscous damping of the output, N m s/rad
i1 = 12               # gear-1 path speed / output speed
i2 = 6                # gear-2 path speed / output speed

[shafts]              # rigid shafts: inertia and damping are expressions (default 0)
input  = { inertia = "I_m",   damping = "c_m", role = "input" }   # exactly one input
output = { inertia = "I_out", damping = "c_o", role = "output" }  # exactly one output
g1 = {}               # gear-1 path, massless (give it an inertia if it has one)
g2 = {}

[[mesh]]              # omega_a = ratio * omega_b; a negative ratio reverses
a = "g1"
b = "output"
ratio = "i1"

[[mesh]]
a = "g2"
b = "output"
ratio = "i2"

[elements]            # slip = omega_a - omega_b; torque -T on a, +T on b
C1 = { kind = "clutch", a = "input", b = "g1" }   # or kind = "one-way-clutch"
C2 = { kind = "clutch", a = "input", b = "g2" }

[gears]               # the elements each gear engages
1 = ["C1"]
2 = ["C2"]
'''

VEHICLE = '''\
# A vehicle and motor file, a starting point for your own (gearsym init --kind vehicle).
# The format: docs/vehicle-format.md. Use it with `--vehicle FILE` on check, map, sweep and
# trajectory, e.g. `gearsym check dct --shift up --speed 65 --accel 1.0 --vehicle FILE`;
# `--set KEY=VALUE` overrides one key for one run. Every key is required; the values here are
# the paper's example vehicle (Beaudoin & Boulet, Table 1 at half payload, and the motor of
# its section 3.1). SI units, except n_max in rpm as on the command line.

name = "my-vehicle"    # shown in outputs (default: the file's name)
title = "My vehicle"   # free text

# Vehicle and road (the road load of the paper's Eq:forces)
m = 6500.0             # vehicle mass, kg (1 to 1e6)
r_w = 0.3              # wheel radius, m (0.01 to 5)
A_f = 6.0              # frontal area, m^2 (0 to 100)
C_d = 0.7              # aerodynamic drag coefficient (0 to 5)
C_r = 0.007            # rolling-resistance coefficient (0 to 1)
rho = 1.2              # air density, kg/m^3 (0 to 10)
g = 9.81               # gravity, m/s^2 (0 to 100)
alpha = 0.0            # road slope, rad, uphill positive (-1.5 to 1.5)

# Driveline between the output shaft and the wheels (section 2.1)
k = 10000.0            # driveline stiffness, N m/rad (1 to 1e9)
d = 75.0               # driveline damping, N m s/rad (0 to 1e9)

# Motor (Assumption 1: T_avail(w) = min(T_max, P_max / w) up to n_max)
P_max = 200000.0       # motor power limit, W (1 to 1e8)
T_max = 450.0          # motor torque limit, N m (0.01 to 1e6)
n_max = 8000.0         # motor speed limit, rpm (1 to 1e6)

# Shift elements
dTdt_max = 20000.0     # clutch torque application rate limit, N m/s (1 to 1e9)
'''

STARTERS = {"planetary": PLANETARY, "parallel": PARALLEL, "vehicle": VEHICLE}

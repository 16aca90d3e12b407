"""Commented starter topology files for ``gearsym init`` (docs/topology-format.md).

Each starter is a complete, valid file (it passes ``gearsym check``) that a user edits into
their own gearbox; the comments say what every key means.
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

STARTERS = {"planetary": PLANETARY, "parallel": PARALLEL}

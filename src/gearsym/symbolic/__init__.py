"""The symbolic layer: topology files to closed forms (SymPy). Topology, expressions,
kinematics, reduced shift models, canonical forms, the theorems on the C-form, the driveline."""

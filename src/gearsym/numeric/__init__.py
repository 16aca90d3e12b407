"""The numeric layer: runs the generated modules (NumPy, SciPy; no SymPy). The model loader,
the solver's types, Theorems 1-3 and the braking shift, trajectories and the forward
simulation."""

"""The paper, recomputed: its scenarios (Table 3), limit figures, motor selection (Table 2),
Table 4, the figures and the report of ``gearsym reproduce``."""

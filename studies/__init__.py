"""Studies built on the engine: numerical stability, error against run time, force dipole
against chi, the reduced-scale collective-states study."""

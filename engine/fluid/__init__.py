"""The MPCD fluid: collision grid and binning, streaming, collision rules."""

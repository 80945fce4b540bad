"""The MPCD fluid: collision grid and binning, streaming, collision rules.

Importing the package registers the built-in rules (engine.fluid.rules): SRD, MPCD-AT,
MPCD-AT+a and extended MPCD, each defined in its own module beside its collision operation."""
# in this order: the rules' order in messages and tables
from engine.fluid import srd, at, at_a, extended  # noqa: F401, I001  (each registers its Rule)

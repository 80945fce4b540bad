"""Analysis of squirmer-rod trajectories: clusters, local area fraction, correlations,
spectra, order, cluster motion, coarse-grained fields, flow-field multipoles and collective states.

Objects follow freud: ``compute(...)`` returns self, results are properties, and the
periodic midplane box (Lx × Ly) is passed explicitly. Plots live in :mod:`analysis.plots`
(imported on demand, it pulls in matplotlib).
"""
from .clusters import RodClusters
from .correlations import OrientationalAutocorrelation, OrientationalPairCorrelation, VelocityPairCorrelation
from .fields import CoarseGrainedVelocityField, spectral_vorticity
from .geometry import RodGeometry, midplane_box
from .io import RodTrajectory, TrajectoryError, read_rod_trajectory, write_rod_trajectory
from .local_area_fraction import LocalAreaFraction, periodic_voronoi_areas
from .multipoles import BulkMultipoles, SlitMultipoles
from .order import OrderParameters
from .periodic_stokes import PeriodicDipoleFlow
from .spectrum import PowerLawFit, PowerSpectrum, fit_power_law, hankel_power_spectrum
from .cluster_motion import LargestClusterMotion
from .states import STATES, Reference, StateDecision, StateFeatures, StateThresholds, classify_state
from .summary import RunAnalysis, classify_with_references, summary_table, write_summary_table

__all__ = [
    "RodGeometry", "midplane_box", "RodTrajectory", "TrajectoryError", "read_rod_trajectory",
    "write_rod_trajectory", "RodClusters", "LocalAreaFraction", "periodic_voronoi_areas",
    "VelocityPairCorrelation", "OrientationalPairCorrelation", "OrientationalAutocorrelation",
    "PowerSpectrum", "PowerLawFit", "fit_power_law", "hankel_power_spectrum", "OrderParameters",
    "CoarseGrainedVelocityField", "spectral_vorticity", "BulkMultipoles", "SlitMultipoles", "PeriodicDipoleFlow",
    "STATES", "StateThresholds", "StateFeatures", "StateDecision", "classify_state", "Reference",
    "LargestClusterMotion", "RunAnalysis", "classify_with_references", "summary_table", "write_summary_table",
]

"""The state the rod operations of one run share (engine.rods.coupling, engine.rods.md).

`RodCoupling` is built once per run (`attach`, from the scene, the rods and the run's kernels)
and owned by the rod operations: BounceBackRods, RodGhosts, RodGhostMomentum, RodMD and
RepairOverlaps read and write it, nothing else does. It holds

- the rods' cell list (`occupancy`, a RodOccupancy with margin 0.5 a0) and where the rods were
  when it was built: it is rebuilt only when a rod moved farther than half its margin;
- the clearance bounds of the fluid particles from the rod surfaces (a Verlet skin for the fluid:
  each particle keeps a lower bound of its distance from every rod surface, lowered every step
  by its own path and the rods' motion), with the particles tested at this step's bounce-back;
- the fluid's impulses on the rods (dP, dL) until the next MD step adds them to the rods'
  momenta (thesis L3340);
- the rod ghosts of the current step (their slice of the particle buffer and pre-collision
  velocities) between the ghost fill and the collision;
- the counts of bounced, tested, repaired and relocated particles (`stats`).

Checkpoints do not hold it: after a load (`forget`) the cell list is rebuilt and every particle
near a rod is tested, which changes no result (tests/core/test_resume_every_rule.py).
"""
from __future__ import annotations

import torch


class RodCoupling:
    """Shared state of the rod operations of one run."""

    def __init__(self, rods, shape, box, periodic, kT: float, mass: float, dt: float, accel_bound: float = 0.0,
                 kernels=None):
        from engine.rods.coupling import skin_pays
        self.rods, self.shape, self.box, self.periodic = rods, shape, box, periodic
        self.kernels = kernels
        self.dt = float(dt)
        self.dP = torch.zeros_like(rods.position)      # fluid impulses since the last MD step
        self.dL = torch.zeros_like(rods.position)
        self.ghost = None                 # (start, x, v before the collision, rod) of this step's rod ghosts
        self.stats = {"bounced": 0, "repaired": 0}
        self.occupancy = None             # RodOccupancy, rebuilt when the rods moved > margin / 2
        self.occupancy_ref = None         # (positions, axes) when it was built
        self.reach = 0.0                  # farthest sphere motion since it was built, at the bounce-back
        self.bounce_ref = None            # (positions, axes) at this step's bounce-back
        # clearance bounds (None: test every particle in a covered cell) where they pay
        self.skin_on = skin_pays(kT, mass, dt)
        self.clearance = None
        self.pending = 0.0                # rod motion of the last MD step not yet in the bounds
        self.md_motion = 0.0              # sphere motion in the last MD step
        self.skin = 0.0                   # the bounds are exact to this distance
        self.near = None                  # (tested particle indices, their clearance) at the bounce-back
        self.accel_bound = float(accel_bound)   # |body-force acceleration| bound (widens the skin)

    def build_occupancy(self):
        """A fresh cell list of the rods where they are now."""
        from engine.rods.coupling import RodOccupancy
        return RodOccupancy(self.rods.position, self.rods.axis, self.shape, self.box, self.periodic,
                            kernels=self.kernels)

    def motion(self, pos_ref, axis_ref) -> float:
        """Farthest any rod sphere centre moved from the reference positions and axes:
        |dr| + s_max |de| (membership of the union of spheres depends on the centres only)."""
        if self.rods.position.shape[0] == 0:
            return 0.0
        from engine.rods.geometry import min_image
        moved = min_image(self.rods.position - pos_ref, self.box, self.periodic)
        return float((moved.norm(dim=1) + self.shape.half_span * (self.rods.axis - axis_ref).norm(dim=1)).max())

    def refresh_occupancy(self) -> float:
        """Rebuild the cell list if a rod moved by more than half its margin since it was built
        (it then no longer covers every point within 0.25 a0 of every rod); returns the reach."""
        reach = None if self.occupancy is None else self.motion(*self.occupancy_ref)
        if reach is None or reach > 0.5 * self.occupancy.margin:
            self.occupancy = self.build_occupancy()
            self.occupancy_ref = (self.rods.position.clone(), self.rods.axis.clone())
            reach = 0.0
        self.reach = reach
        return reach

    def permute(self, perm):
        """The fluid particles were reordered (engine.fluid.grid.SortParticles)."""
        if self.clearance is not None:
            self.clearance = self.clearance.index_select(0, perm)

    def hand_over(self):
        """Add the fluid's impulses since the last MD step to the rods' momenta (thesis L3340)."""
        st = self.rods
        st.momentum = st.momentum + self.dP
        st.angular_momentum = st.angular_momentum + self.dL
        self.dP.zero_()
        self.dL.zero_()

    def forget(self):
        """After a checkpoint load: rebuild the cell list and test every particle near a rod."""
        self.occupancy = None
        self.clearance = None

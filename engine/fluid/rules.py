"""The collision rules' registry: one `Rule` per rule, defined in the rule's own module beside its
collision operation (engine/fluid/srd.py, at.py, at_a.py, extended.py), registered here.

A rule states its name, its title, the papers' parameters, what it conserves and what the step
must provide for it, its collision operation, and its theory (viscosity with its references,
pressure). Scene validation, the plan, theory by rule, `mpcd validate`, `mpcd bench`, `mpcd choose`
and the studies read rules from here; an unknown rule is an error everywhere
(`fluid.rule: must be one of ...`), never a fallback to another rule's formula.

The built-in rules register when `engine.fluid` is imported (its __init__ imports their modules,
so importing this module registers them too). Adding a rule (docs/layout.md): a module that
defines its collision `Operation` and its `Rule` and calls `register(rule)` on import; its tests;
its docs.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from engine.core.errors import InputError


@dataclass(frozen=True)
class Rule:
    """A collision rule. Subclasses override the theory methods where the rule has one."""
    #: the scene's `fluid.rule` value
    name: str
    #: how the papers write it (MPCD-AT+a)
    title: str
    #: the papers' parameters (physics.md sec. 1; thesis L4462, L8064): n0, dt and the rule's own
    paper_parameters: dict
    #: the collision operation class (engine.core.operation.Operation)
    operation: type
    #: does each cell's angular momentum survive the collision (tests check it, with controls)
    conserves_angular_momentum: bool = False
    #: does the binning keep each cell's sums of positions for the collision (extended rule)
    position_sums: bool = False
    #: do wall and rod ghosts carry only their mean velocity, the collision drawing their thermal
    #: part (engine.fluid.cells.thermal_draws with n_fluid; MPCD-AT and AT+a)
    ghost_noise_in_collision: bool = False
    #: the `fluid` fields the rule reads beside n0, kT, mass, dt (default: the fields of `params`)
    parameters: tuple = ()
    #: `mpcd validate` defaults per case: box edge (cells) and sampled time units
    validation: dict = field(default_factory=dict)
    #: the rule's own keys of a scene's `fluid` section as a frozen dataclass: its defaults are the
    #: scene's, its `validate()` raises InputError naming `fluid.<key>` (None: the rule has none)
    params: type = None

    def __post_init__(self):
        if self.params is not None and not self.parameters:
            object.__setattr__(self, "parameters", tuple(f.name for f in dataclasses.fields(self.params)))

    def params_of(self, fluid):
        """The rule's parameters of a fluid section (the scene's Fluid or a dict; a missing key
        takes its default), validated; None for a rule without parameters."""
        if self.params is None:
            return None
        if isinstance(fluid, dict):
            extra = fluid.get("rule_keys") or {}
            values = {f.name: fluid.get(f.name, extra.get(f.name, f.default)) for f in dataclasses.fields(self.params)}
        else:
            extra = getattr(fluid, "rule_keys", None) or {}
            values = {f.name: getattr(fluid, f.name, extra.get(f.name, f.default))
                      for f in dataclasses.fields(self.params)}
        p = self.params(**values)
        if hasattr(p, "validate"):
            p.validate()
        return p

    def validate(self, fluid) -> None:
        """Check the rule's own fields of a scene's `fluid` section (InputError naming the field)."""
        self.params_of(fluid)

    def viscosity(self, f: dict) -> dict:
        """Shear viscosity of fluid section `f` (kinetic, collisional, total)."""
        raise NotImplementedError(f"no viscosity theory for rule {self.name}")

    def viscosity_references(self, f: dict) -> list:
        """Every reference value of the viscosity, best first: dict(value, error, kind, name)."""
        raise NotImplementedError(f"no viscosity reference for rule {self.name}")

    def pressure(self, f: dict) -> dict:
        """Equation of state; the ideal gas P = n kT unless the rule says otherwise."""
        n, kT = float(f["n0"]), float(f.get("kT", 1.0))
        return {"ideal": n * kT, "collisional": 0.0, "total": n * kT, "ratio": 1.0}


REGISTRY: dict[str, Rule] = {}


def register(rule: Rule) -> Rule:
    """Add `rule` to the registry (a rule module calls this on import); returns it."""
    if not isinstance(rule, Rule):
        raise TypeError(f"register() takes a Rule, got {type(rule).__name__}")
    REGISTRY[rule.name] = rule
    return rule


def unregister(name: str) -> None:
    """Remove a rule (tests that add one from outside the engine clean up with this)."""
    REGISTRY.pop(name, None)


def own_keys() -> set:
    """The keys of a scene's `fluid` section that the registered rules' parameters declare."""
    return {f.name for r in REGISTRY.values() if r.params is not None for f in dataclasses.fields(r.params)}


def names() -> tuple:
    """The registered rules' names, built-in ones first."""
    return tuple(REGISTRY)


def get(name) -> Rule:
    """The rule called `name`; an unknown name is `fluid.rule: must be one of ...` (exit 2)."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise InputError("fluid.rule", "one of " + ", ".join(REGISTRY), name) from None


def of(f) -> Rule:
    """The rule of a fluid section (a dict or the scene's Fluid)."""
    return get(f["rule"] if isinstance(f, dict) else f.rule)


def viscosity(f: dict) -> dict:
    """Viscosity of the fluid section `f`, by its rule."""
    return of(f).viscosity(f)


def viscosity_references(f: dict) -> list:
    """Every reference value for the viscosity of `f`, the one `mpcd validate` compares with first:
    exact theory where there is one, else a measured reference, else the approximation."""
    return of(f).viscosity_references(f)


def pressure(f: dict) -> dict:
    """Pressure of the fluid section `f`, by its rule."""
    return of(f).pressure(f)


def paper_parameters(name: str, **over) -> dict:
    """The papers' fluid section of rule `name`, with `over` (None values ignored) on top."""
    p = dict(get(name).paper_parameters)
    p.update({k: v for k, v in over.items() if v is not None})
    p["rule"] = name
    return p

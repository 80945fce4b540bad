"""Every plan operation's docstring says what it does (not its own name), and every operation of a
full scene describes itself in `mpcd plan` (issue 42's text)."""
import engine.boundaries.body_force  # noqa: F401
import engine.boundaries.lees_edwards  # noqa: F401
import engine.boundaries.walls  # noqa: F401
import engine.fluid  # noqa: F401
import engine.observables  # noqa: F401
import engine.rods.coupling  # noqa: F401
import engine.rods.md  # noqa: F401
from engine.core.operation import Operation


def _all(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _all(sub)


def test_operation_docstrings_describe_the_physics():
    ops = [c for c in _all(Operation) if c.__module__.startswith("engine.")]
    assert len(ops) >= 20
    for c in ops:
        doc = (c.__doc__ or "").strip()
        assert doc and not doc.startswith(c.__name__), c.__name__
        assert "plan operation '" not in doc, c.__name__
        assert len(doc) > 60, (c.__name__, doc)

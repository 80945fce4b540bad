import pytest

from engine import native


@pytest.fixture
def both_paths(monkeypatch):
    """Run `collide(v)` on a copy of sim's velocities twice from the same random state, through
    the native passes and then the torch kernels (engine.native.rows_take patched to False):
    {"native": (result, v), "torch": (result, v)}."""
    def run(sim, collide):
        ws, v0 = sim.ws, sim.v_all.clone()
        state = sim.gen.get_state()
        calls = ws.counter_rng.calls if ws.counter_rng is not None else None
        out = {}
        for path in ("native", "torch"):
            v = v0.clone()
            sim.gen.set_state(state)
            if calls is not None:
                ws.counter_rng.calls = calls
            if path == "torch":
                monkeypatch.setattr(native, "rows_take", lambda *a: False)
            out[path] = (collide(v), v)
        return out
    return run



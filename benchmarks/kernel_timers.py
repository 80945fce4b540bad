"""The benchmarks' hook into a step's fused kernels: every kernel of a simulation's workspace
(engine.core.kernels) wrapped with a timer. Lives beside the benchmarks, not in the engine, so
that benchmarks/kernel_breakdown.py can time older checkouts too (A/B)."""
import time


def time_kernels(sim, record):
    """Wrap every fused kernel of `sim.ws.k`: after each call, record(name, seconds, args,
    result), the seconds being the kernel's own (the recording is outside them)."""
    k = sim.ws.k
    for name in list(vars(k)):
        f = getattr(k, name)
        if not callable(f):
            continue

        def timed(*args, _f=f, _n=name, **kw):
            t0 = time.perf_counter()
            r = _f(*args, **kw)
            record(_n, time.perf_counter() - t0, args, r)
            return r
        setattr(k, name, timed)

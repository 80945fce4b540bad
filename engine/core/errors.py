"""Input errors: one clear line naming the field and the allowed values (exit code 2)."""
import math


def finite_number(x) -> bool:
    """Is `x` a finite real number (not a bool, not NaN/Inf, not text)? The inputs' one test."""
    try:
        return not isinstance(x, bool) and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


class InputError(ValueError):
    """Bad user input. `str(err)` is the one line the CLI prints."""

    def __init__(self, field: str, allowed: str, got=None):
        self.field = field
        self.allowed = allowed
        self.got = got
        got_txt = "" if got is None else f" (got {got!r})"
        super().__init__(f"{field}: must be {allowed}{got_txt}")


class SimulationError(RuntimeError):
    """A run became unphysical; the message names the step, the quantity and a likely cause."""

"""Input errors: one clear line naming the field and the allowed values (exit code 2)."""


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

"""The project's exceptions: flat, one line each, and each also the builtin it resembles."""


class StochError(Exception):
    """Base class of every error stoch-pi raises on purpose."""


class InputError(StochError, ValueError):
    """Bad input (a file, a field, an argument): the CLI prints it on one line and exits 2."""


class FaultError(StochError, RuntimeError):
    """A runtime fault (hardware, sensors, safety): the CLI exits 1."""


class BusError(FaultError):
    """A bus (I2C, SPI) that failed twice in a row within one tick: the loop cuts the outputs in that tick."""


def field_error(source: str, field: str, problem: str) -> InputError:
    """An InputError that names where the bad value came from, which field, and what was wrong."""
    return InputError(f"{source}: {field}: {problem}")

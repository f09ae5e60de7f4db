"""One error type that the CLI turns into a message, a hint and an exit code."""
from __future__ import annotations

BAD_INPUT, SOLVER_FAILED, IO_FAILED = 2, 3, 4


class FoscError(Exception):
    """An error a user can act on: what is wrong (message) and what to do (hint)."""

    def __init__(self, message: str, hint: str = "", exit_code: int = BAD_INPUT):
        super().__init__(message)
        self.message = message
        self.hint = hint
        self.exit_code = exit_code

    def __str__(self) -> str:
        return self.message + (f"\nhint: {self.hint}" if self.hint else "")


class SolverError(FoscError):
    """A solver run that failed; `history` keeps what it computed before failing."""

    def __init__(self, message: str, hint: str = "", exit_code: int = SOLVER_FAILED):
        super().__init__(message, hint, exit_code)
        self.history = None

    def with_history(self, history) -> "SolverError":
        self.history = history
        return self

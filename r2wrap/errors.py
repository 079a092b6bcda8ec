"""Named exceptions raised by r2wrap.

Every error raised on user input is a subclass of :class:`R2Error`, so ``except r2wrap.R2Error``
catches them all; the ``ValueError`` / ``ImportError`` bases keep ``except ValueError`` working.
"""

from __future__ import annotations

__all__ = [
    "BonusAboveBoundError",
    "CorruptDatasetError",
    "DependencyNotInstalled",
    "GammaMismatchError",
    "InvalidParameterError",
    "MissingGammaError",
    "MissingSuccessSignalError",
    "NoDemonstrationsError",
    "R2Error",
    "ScheduleConflictError",
    "SpaceMismatchError",
    "UndiscountedBoundWarning",
]


class R2Error(Exception):
    """Base class of every error r2wrap raises on purpose."""


class InvalidParameterError(R2Error, ValueError):
    """An argument is outside what is allowed; the message names it, the value and what is valid."""


class BonusAboveBoundError(InvalidParameterError):
    """The bonus exceeds the bound of the paper's eq. (1), which would change the optimal policy."""


class MissingGammaError(InvalidParameterError):
    """A buffer whose contents depend on γ was built without ``gamma``; the message shows what to write."""


class GammaMismatchError(InvalidParameterError):
    """A replay buffer's γ is not the model's; the message names both and what to write."""


class MissingSuccessSignalError(R2Error, KeyError):
    """The environment reports no success signal and no ``success_fn`` was given."""

    def __str__(self) -> str:  # KeyError would otherwise quote the whole message
        return str(self.args[0]) if self.args else ""


class ScheduleConflictError(InvalidParameterError):
    """New schedule settings for a model that already carries an R² schedule (after a learn or a load)."""


class SpaceMismatchError(InvalidParameterError):
    """Demonstrations (or a dataset) do not match the spaces of the buffer or env."""


class DependencyNotInstalled(R2Error, ImportError):
    """An optional dependency is missing; the message says which extra to install."""


class CorruptDatasetError(R2Error):
    """A dataset file is missing, unreadable, or holds arrays other than its metadata's digest says.

    The message names the file and what differs.
    """


class NoDemonstrationsError(R2Error, RuntimeError):
    """A learner or buffer was asked for demonstration rows before any demonstrations were written.

    The message says how to give them (or how to turn the demonstration share off).
    """


class UndiscountedBoundWarning(UserWarning):
    """A default bonus was computed without the learner's ``gamma``: the undiscounted bound R/L.

    That bound is above eq. (1) for every discounted learner (R/L = 20 for R = 100, L = 5, against
    19.4 at γ = 0.99 and 17.1 at γ = 0.95). Pass ``gamma`` (``gamma=1.0`` asks for it on purpose).
    """

"""What the motion controller raises when it cannot set an action up (re-exported by :mod:`core.control.controller`).

Both live here, below the controller and the set-up it calls (:mod:`core.control.landing`,
:mod:`core.control.regions_of_interest`), so that set-up can raise them without importing the controller.
"""

from __future__ import annotations

__all__ = ["ControlError", "RegionFull"]


class ControlError(ValueError):
    """An action the controller cannot set up (unknown object or location, scene without geometry)."""


class RegionFull(ControlError):
    """A relaxed hold into a region whose free space cannot take the held object (issue 9)."""

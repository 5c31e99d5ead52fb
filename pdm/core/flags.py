"""Row flags and statuses, defined once: the reason bits of every evaluated row and the status they imply.

The integer values are stored in results folders (``summary.parquet``, chunks, the manifest's flag table) and
must never change: folders written before still resume and read the same. :data:`pdm.core.metrics.FLAGS` and
:data:`pdm.core.metrics.STATUS` are derived views of these enums (bit -> text, index -> name).

Both are ``int`` subclasses, so they work unchanged inside JAX code (``flags & Flag.LIFT_OFF``,
``jnp.where(lifted, Flag.LIFT_OFF, 0)``: Python-int weak typing, the result keeps the array's dtype).
"""

from __future__ import annotations

import enum

__all__ = ["FAILED_MASK", "FLAG_TEXT", "INVALID_MASK", "SLIP_MASK", "Flag", "Status"]


class Status(enum.IntEnum):
    """Outcome of one row (column ``status``): the worst class of its :class:`Flag` bits."""

    OK = 0
    SLIPS = 1
    INVALID = 2
    FAILED = 3

    @property
    def text(self) -> str:
        """The stored name ('ok', 'slips', 'invalid', 'failed')."""
        return self.name.lower()


class Flag(enum.IntFlag):
    """Reason bits of one row (column ``flags``). Invalid inputs first (status 'invalid': the rules of
    :data:`pdm.core.params.RULES`), then outcomes of the simulation."""

    NONE = 0
    RADII_ORDER = 1
    SIZE_RANGE = 2
    SLOPE_RANGE = 4
    FRICTION_RANGE = 8
    AXLE_LENGTH = 16
    NO_START = 32
    LIFT_OFF = 64
    FRICTION_EXCEEDED = 128
    NON_FINITE = 256
    SLID = 512
    SETTINGS_RANGE = 1024


#: The text of each bit, exactly as stored in the manifest's flag table and shown by ``describe_flags``.
FLAG_TEXT: dict[Flag, str] = {
    Flag.RADII_ORDER: "object.r_big must be larger than object.r_small",
    Flag.SIZE_RANGE: "object sizes out of range (radii, width 1 mm-1 m; axle 1 mm-10 m; axle_radius < r_small; "
    "density 1-25,000 kg/m^3; axle mass 0-100 kg)",
    Flag.SLOPE_RANGE: "platform.slope must be in (0, 45] deg",
    Flag.FRICTION_RANGE: "friction out of range (0 <= mu_dynamic <= mu_static <= 2; 0 <= rolling_resistance <= 0.5)",
    Flag.AXLE_LENGTH: "object.axle_length must exceed the wheel width and r_big - r_small",
    Flag.NO_START: "does not start rolling: rolling resistance holds it (c_rr cos(alpha) >= tan(slope))",
    Flag.LIFT_OFF: "a wheel lifts off the surface",
    Flag.FRICTION_EXCEEDED: "required friction exceeds contact.mu_static",
    Flag.NON_FINITE: "non-finite result",
    Flag.SLID: "a contact slid in the twin simulation",
    Flag.SETTINGS_RANGE: "simulation or contact-model settings out of range (see pdm.core.params.RULES)",
}

#: Bits that make a row 'invalid' (its inputs break a rule), 'slips' and 'failed'.
INVALID_MASK = (
    Flag.RADII_ORDER
    | Flag.SIZE_RANGE
    | Flag.SLOPE_RANGE
    | Flag.FRICTION_RANGE
    | Flag.AXLE_LENGTH
    | Flag.NO_START
    | Flag.SETTINGS_RANGE
)
SLIP_MASK = Flag.LIFT_OFF | Flag.FRICTION_EXCEEDED | Flag.SLID
FAILED_MASK = Flag.NON_FINITE

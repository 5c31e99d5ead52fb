"""The model registry's metadata: every fidelity level's name, display name, capabilities, settings section and
the module that defines it -- without importing a single kernel (no JAX model code), so that the layers that may
not import :mod:`pdm.models` (``io``, and anything that only needs names) read the same list.

:mod:`pdm.models.registry` resolves a name to the model object (:class:`pdm.models.protocol.Model`) by importing
:attr:`ModelInfo.module` on first use. Adding a model is one new module that defines ``MODEL`` and one
:func:`register` line in :data:`_BUILTIN` below (``docs/architecture.md``: a walkthrough).
"""

from __future__ import annotations

import dataclasses
import enum

from .errors import ConfigError

__all__ = [
    "SHARED_SECTIONS",
    "Capability",
    "ModelInfo",
    "Stepping",
    "analytic_names",
    "get",
    "names",
    "register",
    "unregister",
    "uses",
    "vehicle_models",
]


class Capability(enum.IntFlag):
    """What a model offers; the engine (:mod:`pdm.models.batch`) and every caller ask these, never a name."""

    #: ``metrics(p)`` and ``trajectory(p)`` are pure JAX functions of ONE parameter set (vmappable, jittable)
    ROW_KERNEL = 1
    #: a batched pipeline over whole chunks (a simulator with a per-batch template, or host code)
    BATCHED = 2
    #: forward-mode derivatives of its metrics (``jax.jacfwd``)
    FORWARD = 4
    #: reverse-mode derivatives (``jax.jacrev``); the twin only with one solver iteration
    REVERSE = 8
    #: central differences of its own (host) runs (``twin.derivatives: central``)
    CENTRAL = 16
    #: several backends, chosen by the ``backend`` field of its settings section
    BACKENDS = 32
    #: the small wheel centre moves exactly on a circle about a pivot (``pivot_radius(p)``): state_at places it
    ON_CIRCLE = 64
    #: compliant contacts: slip is measured (creep, peak slip speeds); the rigid models report 0
    CONTACT = 128
    #: the paper's geometry (no axle tilt: :func:`pdm.core.geometry.paper_geometry`); the others use the tilted one
    PAPER_GEOMETRY = 256
    #: runs a wheeled body (:attr:`pdm.core.params.Params.vehicle`, issue 28); a model without it refuses one
    VEHICLE = 512


class Stepping(enum.IntEnum):
    """How one row's model steps are counted (:func:`pdm.core.limits.steps_per_row`): ``FRAMES`` one step per
    trajectory sample (closed forms); ``SUBSTEPS`` (n_frames - 1) x the section's ``substeps`` (fixed-step RK4);
    ``TIMESTEP`` (n_frames - 1) x the steps per frame at the section's largest ``timestep`` (a simulator)."""

    FRAMES = 0
    SUBSTEPS = 1
    TIMESTEP = 2


#: The sections of the shared parameters (the object, the platform, the contact, the run's window) that every
#: built-in model reads; a model's own settings section (``twin``, ``penalty``) is read by that model alone.
SHARED_SECTIONS = ("object", "platform", "contact", "simulation")


@dataclasses.dataclass(frozen=True)
class ModelInfo:
    """One registered model. ``name`` the value of ``--model`` / a spec's ``model:``; ``display`` how a person
    reads it (table headers, plot legends); ``module`` the dotted module defining ``MODEL``; ``section`` the
    :class:`pdm.core.params.Params` section of its own settings (``"twin"``, ``"penalty"``) or None; ``reads`` the
    sections of shared parameters it reads (its own ``section`` is always read): what a sensitivity map varies,
    what a report lists as its inputs (:func:`uses`)."""

    name: str
    display: str
    module: str
    capabilities: Capability
    section: str | None = None
    reads: tuple[str, ...] = SHARED_SECTIONS
    #: model steps a second on a 2-core machine, the fast end of what was measured (core.limits: work estimates)
    steps_per_second: float = 5e5
    stepping: Stepping = Stepping.FRAMES

    @property
    def sections(self) -> tuple[str, ...]:
        """Every :class:`pdm.core.params.Params` section this model reads: ``reads`` and its own settings."""
        return (*self.reads, self.section) if self.section and self.section not in self.reads else self.reads

    def has(self, cap: Capability) -> bool:
        """True when the model has every capability in ``cap``."""
        return (self.capabilities & cap) == cap

    @property
    def analytic(self) -> bool:
        """A pure-JAX per-row model (metrics and trajectory of one parameter set, no batched pipeline)."""
        return self.has(Capability.ROW_KERNEL)


_REGISTRY: dict[str, ModelInfo] = {}


def register(info: ModelInfo) -> ModelInfo:
    """Add a model (a second one of the same name is refused: unregister it first)."""
    if info.name in _REGISTRY:
        raise ValueError(f"model {info.name!r} is already registered")
    _REGISTRY[info.name] = info
    return info


def unregister(name: str) -> None:
    """Remove a model (tests register a toy model and remove it again)."""
    _REGISTRY.pop(name, None)


_C = Capability
# Steps a second: README's measurements (the twin's 400-row map, 4.8e6 steps, in ~2 min; the penalty model's
# 1,000 runs, 1.2e7 steps, in 15-30 s), the fast end, so that a work estimate errs short.
_BUILTIN = (
    ModelInfo(
        "paper",
        "paper model",
        "pdm.models.paper",
        _C.ROW_KERNEL | _C.FORWARD | _C.REVERSE | _C.ON_CIRCLE | _C.PAPER_GEOMETRY,
        steps_per_second=5e8,
    ),
    ModelInfo(
        "rolling",
        "rolling",
        "pdm.models.rolling",
        # ON_CIRCLE: the object's small wheel (a vehicle's reference wheel) moves on a circle about A
        _C.ROW_KERNEL | _C.FORWARD | _C.REVERSE | _C.ON_CIRCLE | _C.VEHICLE,
        reads=(*SHARED_SECTIONS, "release"),  # the trajectory and the end of a run start at release.heading
        steps_per_second=2e8,
    ),
    ModelInfo(
        "twin",
        "twin",
        "pdm.models.twin.model",
        _C.BATCHED | _C.FORWARD | _C.REVERSE | _C.CENTRAL | _C.BACKENDS | _C.CONTACT,
        section="twin",
        reads=(*SHARED_SECTIONS, "release"),  # the scene's initial pose
        steps_per_second=5e4,
        stepping=Stepping.TIMESTEP,
    ),
    ModelInfo(
        "penalty",
        "penalty",
        "pdm.models.penalty",
        _C.ROW_KERNEL | _C.FORWARD | _C.REVERSE | _C.CONTACT,
        section="penalty",
        steps_per_second=5e5,
        stepping=Stepping.SUBSTEPS,
    ),
)
for _info in _BUILTIN:
    register(_info)


def names() -> tuple[str, ...]:
    """Every registered model name, in registration order (paper, rolling, twin, penalty, then any added)."""
    return tuple(_REGISTRY)


def analytic_names() -> tuple[str, ...]:
    """The pure-JAX per-row models (:attr:`ModelInfo.analytic`)."""
    return tuple(n for n, i in _REGISTRY.items() if i.analytic)


def vehicle_models() -> tuple[str, ...]:
    """The models that run a vehicle (capability ``VEHICLE``), in registration order."""
    return tuple(n for n, i in _REGISTRY.items() if i.has(Capability.VEHICLE))


def get(name: str) -> ModelInfo:
    """The :class:`ModelInfo` of ``name``; a :class:`ConfigError` naming the choices otherwise."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ConfigError("model", name, "must be one of " + ", ".join(_REGISTRY)) from None


def uses(path: str, model: str) -> bool:
    """Whether ``model`` reads the parameter at ``path`` (a dotted path such as ``twin.timestep``): asked of the
    model's :attr:`ModelInfo.sections`, at call time, so a model registered later answers too."""
    return path.partition(".")[0] in get(model).sections

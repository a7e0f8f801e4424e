"""The optimiser's contract: :class:`OptimizerSpec`, the fields every optimiser reads, and
each kind's own options, the part of a task spec that steers its optimiser.

The options of each kind are data (stored with the task, sent over the API), so their
models are contracts and live here, below the optimisers (``shared.optim``) that read them.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    Field,
    SerializeAsAny,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from shared.contract import Contract, Finite
from shared.registry import lookup


class OptimizerOptions(Contract):
    """Base of an optimiser's own options: each kind's model below alone checks them, and the
    kind's optimiser class (``shared.optim``) names the same model (``options_model``)."""


class ZeroGradsOptions(OptimizerOptions):
    """ZeroGrads' own options (the paper's public code's defaults, docs/architecture.md §6)."""

    sigma: Finite = Field(0.15, gt=0, description="initial probe spread")
    sigma_decay: Finite = Field(0.99, gt=0, le=1, description="σ factor per iteration")
    sigma_min: Finite = Field(0.0, ge=0, description="floor of the σ schedule")
    surrogate_hidden: int = Field(64, ge=1, le=4096)
    surrogate_steps: int = Field(100, ge=1, le=100_000)
    surrogate_lr: Finite = Field(1e-2, gt=0)
    weight_steps: int = Field(3, ge=1, le=10_000)
    weight_lr: Finite = Field(1e-2, gt=0)
    antithetic: bool = False
    replay: bool = Field(False, description="re-use earlier samples with importance weights")
    replay_window: int = Field(4, ge=1, le=1000, description="iterations of samples replayed")
    replay_weighting: Literal["own", "mixture"] = Field(
        "own",
        description="density of a replayed sample: its own iteration's, or the window's mixture",
    )
    max_redraws: int = Field(
        2, ge=0, le=100, description="rounds of redrawing diverged samples per iteration"
    )

    @model_validator(mode="after")
    def _sigma_floor(self) -> ZeroGradsOptions:
        if self.sigma_min > self.sigma:
            raise ValueError(f"sigma_min = {self.sigma_min} is above sigma = {self.sigma}")
        return self


class RandomSearchOptions(OptimizerOptions):
    """Random search reads only the common fields."""


class CMAESOptions(OptimizerOptions):
    """CMA-ES's own options."""

    sigma: Finite = Field(0.15, gt=0, description="initial step size, in the unit cube")


class TPEOptions(OptimizerOptions):
    """TPE reads only the common fields (Optuna's defaults otherwise)."""


OPTIONS_MODELS: dict[str, type[OptimizerOptions]] = {
    "zerograds": ZeroGradsOptions,
    "random": RandomSearchOptions,
    "cmaes": CMAESOptions,
    "tpe": TPEOptions,
}
"""The optimiser kinds a spec may name, each with the model of its own options, in the order
they are listed. ``shared.optim.registry.OPTIMIZERS`` implements each kind, and no other:
the two are checked equal where the optimisers are registered."""


def _known_optimizer_kind(kind: str) -> str:
    lookup(OPTIONS_MODELS, kind, "optimiser")  # UnknownKey (a ValueError) naming the kinds
    return kind


OptimizerKind = Annotated[
    str, Field(min_length=1, max_length=64), AfterValidator(_known_optimizer_kind)
]
"""An optimiser's name, one of :data:`OPTIONS_MODELS`."""


LEGACY_OPTIMIZER_DEFAULTS: dict[str, Any] = {
    "sigma": 0.15,
    "sigma_decay": 0.99,
    "surrogate_hidden": 64,
    "surrogate_steps": 100,
    "surrogate_lr": 1e-2,
    "weight_steps": 3,
    "weight_lr": 1e-2,
    "replay": False,
    "antithetic": False,
    "sigma_min": 0.0,
    "replay_window": 4,
    "replay_weighting": "own",
    "max_redraws": 2,
}
"""The options an ``OptimizerSpec`` once carried flat, for every optimiser, and their
defaults. A stored spec names all of them; one at its default means nothing to an optimiser
that lacks it, and is dropped when such a spec is read again."""


class OptimizerSpec(Contract):
    """The optimiser: its kind, the fields every optimiser reads, and the kind's own options.

    ``options`` are checked by the kind's model in :data:`OPTIONS_MODELS`
    (``ZeroGradsOptions``, ``CMAESOptions``, …). For specs written before options had their own model, an option
    given beside the common fields is moved under ``options``; one that the kind does not
    have is refused, naming the kind's options (defaults of the paper's public code,
    docs/architecture.md §6).
    """

    kind: OptimizerKind = "zerograds"
    seed: int = Field(0, ge=0)
    iterations: int = Field(100, ge=1, le=100_000)
    probes: int = Field(5, ge=1, le=1024, description="probes per iteration")
    alpha_draws: int = Field(1, ge=1, le=64, description="α draws per probe")
    deterministic: bool = Field(False, description="fix α (the paper's Sec. 9.3 variant)")
    options: SerializeAsAny[OptimizerOptions] = Field(
        default_factory=OptimizerOptions, description="the kind's own options"
    )

    @model_validator(mode="before")
    @classmethod
    def _route_flat_options(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        flat = {k: v for k, v in data.items() if k not in cls.model_fields}
        if not flat and isinstance(data.get("options"), OptimizerOptions):
            return data
        options_model = _options_model(data.get("kind", "zerograds"))
        if options_model is None:
            return data  # the kind's own validator names the known kinds
        given = data.get("options") or {}
        options = dict(given.model_dump() if isinstance(given, OptimizerOptions) else given)
        kind = data.get("kind", "zerograds")
        unknown: list[InitErrorDetails] = []
        for name, value in flat.items():
            if name in options_model.model_fields:
                if name in options:
                    raise ValueError(f"{name!r} is given both flat and under options")
                options[name] = value
            elif name not in LEGACY_OPTIMIZER_DEFAULTS or value != LEGACY_OPTIMIZER_DEFAULTS[name]:
                known = ", ".join(options_model.model_fields) or "none"
                message = f"optimiser {kind!r} has no option {name!r} (its options: {known})"
                unknown.append(
                    {
                        "type": PydanticCustomError("unknown_option", message),
                        "loc": (name,),
                        "input": value,
                    }
                )
        common = {k: v for k, v in data.items() if k in cls.model_fields}
        if not flat:
            return common | {"options": options}
        # validated here, so that a refusal names the field where it was given
        errors: list[Any] = []
        try:
            validated: OptimizerOptions | None = options_model.model_validate(options)
        except ValidationError as exc:
            validated = None
            for err in exc.errors():
                where = tuple(err["loc"])
                if where and where[0] not in flat:
                    where = ("options", *where)
                errors.append({**err, "loc": where})
        if errors or unknown:
            raise ValidationError.from_exception_data(cls.__name__, errors + unknown)
        return common | {"options": validated}

    @field_validator("options", mode="wrap")
    @classmethod
    def _kind_options(cls, value: Any, handler: Any, info: ValidationInfo) -> OptimizerOptions:
        options_model = _options_model(info.data.get("kind")) if "kind" in info.data else None
        if options_model is None:
            return OptimizerOptions()  # the kind was refused already
        if isinstance(value, options_model):
            return value
        return options_model.model_validate(value)


def _options_model(kind: Any) -> type[OptimizerOptions] | None:
    """The options model of an optimiser kind; None when the kind is unknown."""
    return OPTIONS_MODELS.get(kind) if isinstance(kind, str) else None

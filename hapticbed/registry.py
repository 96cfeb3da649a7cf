"""Registries of the replaceable blocks a scenario names: devices, estimators, renderers,
passivity layers, actuation allocators and operators.

A block is registered as a pydantic parameter model (a :class:`Block` subclass whose `type`
field is its name) with a `build(...)` method that makes the working object. A scenario
section such as ``[environment] type = "wall"`` is validated against the registered model of
that name; an unknown name is an error listing the registered ones. Scenarios can only name
registered blocks, never import paths or callables.

Third-party packages add blocks through entry points, one group per kind
(``hapticbed.renderers``, ``hapticbed.estimators``, ...): each entry point loads a Block
subclass, registered under its `type` literal.

The six kinds, what `build` receives and the protocol of what it returns:

    section       group                   build(...) ->  object's protocol (base class)
    [device]      hapticbed.devices       (physics) ->   devices.base.Device: fk, jacobian, kinematics,
                  (keyed by `model`)                     joint_torque, motors, sensed_joints, task_axes
    [estimator]   hapticbed.estimators    (period_s, resolution, noise_std) -> estimation.Estimator:
                                                         reset(y0), update(y) -> velocity
    [environment] hapticbed.renderers     () ->          rendering.Renderer: reset(ctx),
                                                         force(t, x, v) -> f; depth(x), geometry()
    [passivity]   hapticbed.passivity     (inner) ->     a Renderer wrapping the environment's
    [actuation]   hapticbed.allocators    (device) ->    actuation.Allocator: reset(ctx),
                                                         allocate(tau) -> motor commands
    [operator]    hapticbed.operators     () ->          operator.Operator: prepare(device),
                                                         reset(ctx), rows[k] for the hand's actuators

Per-tick methods take and return Python floats/lists (the loop is scalar Python; see loop.py).
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any, ClassVar, get_args

from pydantic import BaseModel, ConfigDict, ValidationError


class Block(BaseModel):
    """Base of every block's parameters: strict (unknown keys rejected), immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    kind: ClassVar[str] = ""

    def build(self, *args: Any, **kwargs: Any) -> Any:  # pragma: no cover - interface
        raise NotImplementedError


class BlockError(Exception):
    """A section failed validation: `loc` is the dotted path inside it, `message` what was expected."""

    def __init__(self, loc: str, message: str) -> None:
        super().__init__(f"{loc}: {message}")
        self.loc, self.message = loc, message


class ConfigError(ValueError):
    """A scenario that validates field by field but does not fit the device it runs on
    (found when the blocks are built). Its message starts with the field's dotted path."""


class Registry:
    def __init__(self, kind: str, section: str, group: str, key: str = "type") -> None:
        self.kind, self.section, self.group, self.key = kind, section, group, key
        self._items: dict[str, type[Block]] = {}
        self._loaded = False

    def register(self, cls: type[Block]) -> type[Block]:
        """Class decorator: register a Block under the literal value of its `type` field."""
        field = cls.model_fields.get(self.key)
        names = get_args(field.annotation) if field is not None else ()
        if len(names) != 1 or not isinstance(names[0], str):
            raise TypeError(f"{cls.__name__}.{self.key} must be a Literal with one name")
        name = names[0]
        if name in self._items and self._items[name] is not cls:
            raise ValueError(f"{self.kind} {name!r} is registered twice")
        self._items[name] = cls
        return cls

    def _load_plugins(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for ep in entry_points(group=self.group):
            where = f"plug-in {ep.value!r} (entry point {ep.name!r} in group {self.group})"
            try:
                cls = ep.load()
            except Exception as exc:  # a broken plug-in is named, not a traceback
                raise BlockError(f"{self.section}.{self.key}",
                                 f"{where} failed to load: {type(exc).__name__}: {exc}") from None
            if not (isinstance(cls, type) and issubclass(cls, Block)):
                raise BlockError(f"{self.section}.{self.key}",
                                 f"{where} is not a hapticbed.registry.Block subclass")
            self.register(cls)

    def names(self) -> list[str]:
        self._load_plugins()
        return sorted(self._items)

    def get(self, name: str) -> type[Block]:
        self._load_plugins()
        if name not in self._items:
            raise BlockError(f"{self.section}.{self.key}",
                             f"expected one of {', '.join(self.names())}, got {name!r}")
        return self._items[name]

    def validate(self, data: Any) -> Block:
        """Validate a scenario section (a dict, or an already built Block)."""
        if isinstance(data, Block):
            data = data.model_dump(mode="json")
        if not isinstance(data, dict):
            raise BlockError(self.section, f"expected a table, got {data!r}")
        if self.key not in data:
            raise BlockError(f"{self.section}.{self.key}",
                             f"missing (one of {', '.join(self.names())})")
        cls = self.get(data[self.key])
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            err = exc.errors()[0]
            loc = ".".join([self.section, *[str(p) for p in err["loc"]]])
            raise BlockError(loc, describe(err)) from None


def describe(err: dict[str, Any]) -> str:
    """One pydantic error as 'what was expected, got what'."""
    typ, msg, got = err["type"], err["msg"], err.get("input")
    if typ == "extra_forbidden":
        return "unknown key"
    if typ == "missing":
        return "missing required field"
    if typ == "literal_error":
        return f"expected {err.get('ctx', {}).get('expected', msg)}, got {got!r}"
    if msg.startswith("Value error, "):
        return "expected " + msg[len("Value error, "):]
    return f"{msg[0].lower()}{msg[1:]}, got {got!r}"


devices = Registry("device", "device", "hapticbed.devices", key="model")
estimators = Registry("estimator", "estimator", "hapticbed.estimators")
renderers = Registry("renderer", "environment", "hapticbed.renderers")
passivity = Registry("passivity layer", "passivity", "hapticbed.passivity")
allocators = Registry("actuation allocator", "actuation", "hapticbed.allocators")
operators = Registry("operator", "operator", "hapticbed.operators")

BLOCKS: dict[str, Registry] = {r.section: r for r in
                               (devices, estimators, renderers, passivity, allocators, operators)}

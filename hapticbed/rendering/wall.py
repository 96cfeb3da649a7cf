"""Virtual wall: a half-space with the unilateral spring-damper law (Koul et al. eq. 1).

The wall fills n.x < offset (n: unit outward normal). With penetration p = offset - n.x and
normal velocity v_n = n.v, the force is f = (K p - B v_n) n for p > 0 and zero outside:
E(z) = K + B (z - 1)/(T z) when v is the backward difference. With `no_pull` the magnitude is
clipped at zero so the wall never pulls the handle in while it leaves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from operator import mul
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator

from hapticbed.registry import Block, ConfigError, renderers
from hapticbed.rendering.base import LoopContext, Renderer


@renderers.register
class WallParams(Block):
    """`[environment] type = "wall"`: half-space n.x < offset_m, outward unit normal n."""

    type: Literal["wall"]
    normal: tuple[float, ...] = (0.0, 1.0)
    offset_m: float = 0.1
    stiffness_n_per_m: float = Field(15000.0, ge=0)
    damping_n_s_per_m: float = 0.0
    no_pull: bool = False

    @field_validator("normal")
    @classmethod
    def _unit(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        norm = math.sqrt(sum(c * c for c in v))
        if not v or norm == 0.0:
            raise ValueError("a non-zero vector")
        return tuple(c / norm for c in v)

    def build(self) -> Wall:
        return Wall(self.normal, self.offset_m, self.stiffness_n_per_m, self.damping_n_s_per_m,
                    self.no_pull)


class Wall(Renderer):
    def __init__(self, normal: Sequence[float], offset_m: float, stiffness_n_per_m: float,
                 damping_n_s_per_m: float, no_pull: bool = False) -> None:
        self.n = [float(c) for c in normal]
        self.offset = float(offset_m)
        self.k = float(stiffness_n_per_m)
        self.b = float(damping_n_s_per_m)
        self.no_pull = no_pull

    def reset(self, ctx: LoopContext) -> None:
        if len(self.n) != ctx.device.n_task:
            raise ConfigError(f"environment.normal: expected {ctx.device.n_task} components for "
                             f"the {ctx.device.name} device, got {len(self.n)}")
        self.zero = [0.0] * len(self.n)

    def force(self, t: float, x: Sequence[float], v: Sequence[float]) -> list[float]:
        n = self.n
        p = self.offset - sum(map(mul, n, x))
        if p <= 0.0:
            return self.zero
        mag = self.k * p - self.b * sum(map(mul, n, v))
        if self.no_pull and mag < 0.0:
            return self.zero
        return [mag * c for c in n]

    def depth(self, x: np.ndarray) -> np.ndarray:
        return self.offset - x @ np.asarray(self.n)

    def geometry(self) -> list[dict[str, Any]]:
        return [{"kind": "plane", "normal": self.n, "offset_m": self.offset}]

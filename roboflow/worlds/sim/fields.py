"""The building blocks of scene files, shared by the scene and its goal: a strict,
frozen model (a misspelt key is an error, not a silent default) and the vectors,
colours and shapes they are written in."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Color = Annotated[tuple[float, float, float], Field(description="RGB, each 0..1")]
Shape = Literal["box", "cylinder", "sphere"]


class Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

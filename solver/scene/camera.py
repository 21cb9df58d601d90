"""``[camera]``: the pinhole camera of ``cordis render``.

Examples
--------
>>> Camera(position=(0.5, -0.5, 0.5), look_at=(0.5, 0.5, 0.5)).to_table()["resolution"]
[320, 240]
>>> Camera(position=(0.5, 0.5, 2.0), look_at=(0.5, 0.5, 0.0))
Traceback (most recent call last):
...
solver.scene.keys.SceneError: camera.up: must not be parallel to the view direction, got (0.0, 0.0, 1.0)
"""  # noqa: E501

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver.scene.keys import MISSING, SceneError, Section, Table, counts, number, point, vector

#: Most pixels along one side of an image.
MAX_PIXELS = 16384


@dataclass(frozen=True, eq=False)
class Camera(Section):
    """Pinhole camera for rendering; it may sit outside the box.

    Parameters
    ----------
    position, look_at : sequence of float
        Eye position and target in [m].
    up : sequence of float
        Up vector, not parallel to the view direction.
    fov : float
        Vertical field of view in [degrees], in (0, 180).
    resolution : sequence of int
        Image (width, height) in pixels.
    """

    position: Any = MISSING
    look_at: Any = MISSING
    up: Any = (0.0, 0.0, 1.0)
    fov: float = 60.0
    resolution: tuple[int, int] = (320, 240)
    key: str = field(default="camera", repr=False, kw_only=True)

    def __post_init__(self) -> None:
        key = self.key
        for name in ("position", "look_at"):
            if getattr(self, name) is MISSING:
                raise SceneError(f"{key}.{name}: missing (required)")
        position = vector(self.position, f"{key}.position")
        look_at = vector(self.look_at, f"{key}.look_at")
        up = vector(self.up, f"{key}.up")
        view = look_at - position
        if not np.linalg.norm(view) > 0:
            raise SceneError(f"{key}.look_at: must differ from position, got {point(look_at)}")
        if not np.linalg.norm(np.cross(view, up)) > 1e-9 * np.linalg.norm(view) * np.linalg.norm(
                up):
            raise SceneError(
                f"{key}.up: must not be parallel to the view direction, got {point(up)}"
            )
        fov = number(self.fov, f"{key}.fov", above=0.0, below=180.0)
        resolution = counts(self.resolution, f"{key}.resolution", 2, "positive integers",
                            maximum=MAX_PIXELS)
        for name, value in (("position", position), ("look_at", look_at), ("up", up),
                            ("fov", fov), ("resolution", resolution)):
            object.__setattr__(self, name, value)

    @classmethod
    def from_table(cls, table: Any, *, key: str = "camera") -> Camera:
        """Read ``[camera]``."""
        t = Table(table, key, ("position", "look_at", "up", "fov", "resolution"))
        return cls(**t.data, key=key)

    def to_table(self) -> dict:
        return {"position": self.position.tolist(), "look_at": self.look_at.tolist(),
                "up": self.up.tolist(), "fov": self.fov, "resolution": list(self.resolution)}

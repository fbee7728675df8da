"""Push-T (gym-pusht) behind the same interface as the robosuite tasks (pipeline/sim/env.py).

A round pusher moves a T-shaped block onto a fixed goal pose on a 512 x 512 table, seen from
above (one camera, `top`). The pipeline works in [-1, 1]: an action is the pusher's target
position and the proprio its position, both scaled from the table's pixels (`to_unit`). The
env's step never renders; `render()` draws the scene once, applies the view shift of a camera
bump (translation in table pixels, rotation in degrees about the view's centre), and resizes
to `image_size` with area averaging. Success is coverage of the goal above
`EnvConfig.success_coverage`: gym-pusht's 0.95 unless `rollouts.success_coverage` says otherwise.
"""

from __future__ import annotations

import os

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.sim.env_base import BaseTaskEnv

TABLE_PX = 512.0


def to_unit(px: np.ndarray) -> np.ndarray:
    """Table pixels [0, 512] -> [-1, 1]."""
    return np.asarray(px, dtype=np.float64) / (TABLE_PX / 2) - 1.0


def to_px(unit: np.ndarray) -> np.ndarray:
    """[-1, 1] -> table pixels [0, 512]."""
    return (np.asarray(unit, dtype=np.float64) + 1.0) * (TABLE_PX / 2)


class PushTTaskEnv(BaseTaskEnv):
    """One Push-T env with seeded resets, on-demand frames and privileged state."""

    def __init__(self, cfg):
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        from gym_pusht.envs.pusht import PushTEnv

        super().__init__(cfg)
        self.env = PushTEnv(obs_type="state", render_mode="rgb_array")
        self.env.reset(seed=0)
        self.view = np.zeros(3)  # (x px, y px, degrees) of the rendered view
        self.coverage = 0.0
        self._success = False

    # -- episode control -------------------------------------------------------------
    def _reset(self, seed: int) -> None:
        self.view = np.zeros(3)  # the undone camera bumps leave it at 0; set, not summed back
        self.env.reset(seed=seed)
        self.coverage = float(self.env._get_coverage())
        self._success = False

    def _step(self, action: np.ndarray) -> None:
        _, _, _, _, info = self.env.step(to_px(action))
        self.coverage = float(info["coverage"])
        self._success = self.coverage > self.cfg.success_coverage

    def shift_camera(self, camera: str, offset) -> None:
        """Camera bump: move the rendered view by (x px, y px) and turn it by degrees."""
        if camera not in self.spec.cameras:
            raise PipelineError(f"task {self.task!r} has no camera {camera!r}")
        self.view = self.view + np.asarray(offset, dtype=np.float64)

    def scale_lights(self, factor: float):
        raise PipelineError("dim_lights needs MuJoCo lights; Push-T is drawn in 2-D (use camera_bump or block_shift)")

    def shift_block(self, mass_scale: float, friction: float):
        """Object shift: scale the block's mass (not its moment of inertia) and give the
        pusher-block contact a friction coefficient (pymunk multiplies the two shapes'
        coefficients, so the pusher's is set to 1). Returns the exact undo."""
        block, pusher = self.env.block, next(iter(self.env.agent.shapes))
        shapes = list(block.shapes)
        saved = (block.mass, block.moment, [s.friction for s in shapes], pusher.friction)
        block.mass = saved[0] * mass_scale
        block.moment = saved[1]
        for s in shapes:
            s.friction = friction
        pusher.friction = 1.0 if friction > 0 else saved[3]

        def undo() -> None:
            block.mass, block.moment = saved[0], saved[1]
            for s, f in zip(shapes, saved[2]):
                s.friction = f
            pusher.friction = saved[3]

        return undo

    # -- observations ------------------------------------------------------------------
    def render(self) -> dict[str, np.ndarray]:
        """Upright uint8 frames [S, S, 3] of the one camera, rendered now ({} with no cameras)."""
        import cv2
        import pygame

        if not self.cfg.cameras:
            return {}

        screen = self.env._draw()
        img = np.ascontiguousarray(np.transpose(np.array(pygame.surfarray.pixels3d(screen)), (1, 0, 2)))
        if np.any(self.view != 0):
            c = TABLE_PX / 2
            m = cv2.getRotationMatrix2D((c, c), float(self.view[2]), 1.0)
            m[:, 2] += self.view[:2]
            img = cv2.warpAffine(
                img, m, (int(TABLE_PX), int(TABLE_PX)), flags=cv2.INTER_LINEAR, borderValue=(255, 255, 255)
            )
        s = self.cfg.image_size
        return {self.cfg.cameras[0]: cv2.resize(img, (s, s), interpolation=cv2.INTER_AREA)}

    def proprio(self) -> np.ndarray:
        """The pusher's position in [-1, 1]."""
        return to_unit(np.array(self.env.agent.position)).astype(np.float32)

    def success(self) -> bool:
        return self._success

    def state(self) -> np.ndarray:
        """Pusher position and velocity, block position, angle, velocity and angular velocity."""
        a, b = self.env.agent, self.env.block
        return np.array(
            [*a.position, *a.velocity, *b.position, b.angle, *b.velocity, b.angular_velocity], dtype=np.float64
        )

    def close(self) -> None:
        self.env.close()

"""Push-T scripted expert: a greedy quasi-static push planner on the block's privileged pose.

gym-pusht's space damping of 0 removes all of a body's velocity within about a tenth of a
second, and the pusher-block contact is frictionless, so a push acts quasi-statically. It moves
the block along the contact normal n. Take a push of one pixel at a contact point r from the
centre of gravity, with k = 1/m + (r x n)^2 / I. The block's centre then moves n / (m k) and
it turns (r x n) / (I k).

At each re-plan the expert scores every reachable contact on the T's outline (every 4 px, the
pusher's centre clear of the block). For each it integrates that model in 2 px steps, up to
80 px, and keeps the depth that most lowers the mean squared distance of the T's 8 keypoints
to the goal's. It picks the contact with the best error drop per step spent (travel plus push)
and executes it in three parts:
- travel to a stand-off point on the contact's normal, around the block when the straight line
  would touch it;
- the push, holding its end until the PD-driven pusher arrives (at most 6 steps);
- a 6 px back-off.
Then it re-plans. Demo noise is Gaussian on each target, in action units.
"""

from __future__ import annotations

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.sim.pusht_env import TABLE_PX, to_unit

# gym-pusht's T (add_tee, scale 30) in the block's frame: the bar x in [-60, 60], y in [0, 30];
# the stem x in [-15, 15], y in [30, 120]. Outline in order, and the env's 8 keypoints.
OUTLINE = np.array([(-60, 0), (60, 0), (60, 30), (15, 30), (15, 120), (-15, 120), (-15, 30), (-60, 30)], float)
KEYPOINTS = np.array([(-60, 0), (60, 0), (60, 30), (-60, 30), (-15, 30), (15, 30), (15, 120), (-15, 120)], float)
PUSHER_RADIUS = 15.0
GAP = 4.0  # px between pusher and block at the start of a push
STANDOFF = 40.0  # px further out along the normal: the approach comes in straight from there
RING = 100.0  # px from the centre of gravity: the detour circle (the T reaches 75 px)
MARGIN = 22.0  # px from the table's edge (the walls are at 5 and 506)
PUSH_STEP, PUSH_MAX = 2.0, 80.0
SPEED = 22.0  # px of target motion per env step when travelling
PUSH_SPEED = 8.0  # px per env step when pushing
DWELL_TOL, DWELL_MAX = 0.5, 6


def _inside(p: np.ndarray) -> bool:
    x, y = p
    return bool((-60 < x < 60 and 0 < y < 30) or (-15 < x < 15 and 30 <= y < 120))


def _dense_outline(spacing: float = 2.0) -> np.ndarray:
    pts = []
    for a, b in zip(OUTLINE, np.roll(OUTLINE, -1, axis=0)):
        k = max(int(np.linalg.norm(b - a) / spacing), 2)
        pts += [a + (b - a) * t for t in np.linspace(0, 1, k, endpoint=False)]
    return np.array(pts)


DENSE = _dense_outline()


def _contacts(spacing: float = 4.0, end_margin: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Contacts the round pusher can reach: (points [N, 2], outward normals [N, 2]), block frame."""
    points, normals = [], []
    for a, b in zip(OUTLINE, np.roll(OUTLINE, -1, axis=0)):
        length = np.linalg.norm(b - a)
        d = (b - a) / length
        n = np.array([d[1], -d[0]])
        if _inside((a + b) / 2 + 2 * n):
            n = -n
        for s in np.arange(end_margin, length - end_margin + 1e-9, spacing):
            c = a + d * s
            centre = c + n * PUSHER_RADIUS
            if not _inside(centre) and np.min(np.linalg.norm(DENSE - centre, axis=1)) >= PUSHER_RADIUS - 0.5:
                points.append(c)
                normals.append(n)
    return np.array(points), np.array(normals)


CONTACT_POINTS, CONTACT_NORMALS = _contacts()


def _rot(th: float) -> np.ndarray:
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s], [s, c]])


def _segment_clearance(p: np.ndarray, q: np.ndarray, pts: np.ndarray) -> float:
    d = q - p
    t = np.clip(((pts - p) @ d) / max(float(d @ d), 1e-9), 0.0, 1.0)
    return float(np.min(np.linalg.norm(pts - (p + t[:, None] * d), axis=1)))


class PushTExpert:
    """Replans a push whenever the last one is done; targets in table pixels, actions in [-1, 1]."""

    def __init__(self, noise: float = 0.0, rng: np.random.Generator | None = None):
        if noise < 0:
            raise PipelineError(f"expert noise must be >= 0, got {noise}")
        self.noise = noise
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.plan: list[tuple[np.ndarray, bool]] = []  # (target px, hold until reached)
        self._held = 0

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.plan = []
        self._held = 0

    def act(self, env) -> np.ndarray:
        e = env.env
        if not self.plan:
            self.plan = self._replan(e)
        target, hold = self.plan[0]
        if hold:
            self._held += 1
            if np.linalg.norm(np.array(e.agent.position) - target) < DWELL_TOL or self._held >= DWELL_MAX:
                self.plan.pop(0)
                self._held = 0
        else:
            self.plan.pop(0)
        action = to_unit(np.clip(target, MARGIN, TABLE_PX - MARGIN))
        if self.noise:
            action = action + self.rng.normal(0.0, self.noise, 2)
        return np.clip(action, -1.0, 1.0)

    # -- planning ------------------------------------------------------------------------
    def _replan(self, e) -> list[tuple[np.ndarray, bool]]:
        block = e.block
        cog_local = np.array(block.center_of_gravity)
        cog = np.array(block.local_to_world(tuple(cog_local)))
        theta = float(block.angle)
        goal_body = e.get_goal_pose_body(e.goal_pose)
        goal = np.array([goal_body.local_to_world(tuple(v)) for v in KEYPOINTS])
        mass, inertia = float(block.mass), float(block.moment)
        agent = np.array(e.agent.position)
        rot = _rot(theta)
        err0 = float(np.mean(np.sum((cog + (KEYPOINTS - cog_local) @ rot.T - goal) ** 2, axis=1)))
        outline = cog + (DENSE - cog_local) @ rot.T
        best = None
        for c_local, n_local in zip(CONTACT_POINTS, CONTACT_NORMALS):
            n_out = rot @ n_local
            contact = cog + rot @ (c_local - cog_local)
            pre = contact + n_out * (PUSHER_RADIUS + GAP)
            if np.any(pre < MARGIN) or np.any(pre > TABLE_PX - MARGIN):
                continue
            depth, err = self._best_depth(-n_out, c_local, n_local, cog_local, cog, theta, mass, inertia, goal, err0)
            if depth is None:
                continue
            travel = self._travel(agent, pre, n_out, outline, cog)
            gain = (err0 - err) / (len(travel) + depth / PUSH_SPEED + 2)
            if best is None or gain > best[0]:
                best = (gain, travel, pre, -n_out, depth)
        if best is None:  # nothing reachable helps: wait a step where we are
            return [(agent, False)]
        _, travel, pre, push_dir, depth = best
        total = depth + GAP
        n = max(int(np.ceil(total / PUSH_SPEED)), 1)
        push = [pre + push_dir * total * (i + 1) / n for i in range(n)]
        plan = [(p, False) for p in travel] + [(p, False) for p in push[:-1]] + [(push[-1], True)]
        return plan + [(push[-1] - push_dir * 6.0, False)]

    @staticmethod
    def _best_depth(u, c_local, n_local, cog_local, cog, theta, mass, inertia, goal, err0):
        """Integrate the quasi-static push along world direction u; the depth with the lowest
        keypoint error, or None when no depth lowers it."""
        best_depth, best_err = None, err0
        for k in range(1, int(PUSH_MAX / PUSH_STEP) + 1):
            rot = _rot(theta)
            r = rot @ (c_local - cog_local)
            n_in = -(rot @ n_local)
            rxn = r[0] * n_in[1] - r[1] * n_in[0]
            kk = 1.0 / mass + rxn**2 / inertia
            s = PUSH_STEP * max(float(u @ n_in), 0.0)
            cog = cog + n_in * s / (mass * kk)
            theta = theta + rxn * s / (inertia * kk)
            err = float(np.mean(np.sum((cog + (KEYPOINTS - cog_local) @ _rot(theta).T - goal) ** 2, axis=1)))
            if err < best_err:
                best_err, best_depth = err, k * PUSH_STEP
        return best_depth, best_err

    @staticmethod
    def _travel(agent, pre, n_out, outline, cog) -> list[np.ndarray]:
        """Targets from the pusher to `pre`: via the stand-off point, round the block on a
        circle when a straight leg would touch it."""
        stand = pre + n_out * STANDOFF
        route = [stand, pre]
        legs = [agent, *route]
        clear = all(_segment_clearance(legs[i], legs[i + 1], outline) > PUSHER_RADIUS + 2 for i in range(len(legs) - 1))
        if not clear:
            a0 = np.arctan2(*(agent - cog)[::-1])
            turn = (np.arctan2(*(stand - cog)[::-1]) - a0 + np.pi) % (2 * np.pi) - np.pi
            k = max(int(np.ceil(abs(turn) / 0.5)), 1)
            route = [
                cog + RING * np.array([np.cos(a0 + turn * i / k), np.sin(a0 + turn * i / k)]) for i in range(k + 1)
            ] + route
        out, p = [], agent
        for q in route:
            q = np.clip(q, MARGIN, TABLE_PX - MARGIN)
            n = max(int(np.ceil(np.linalg.norm(q - p) / SPEED)), 1)
            out += [p + (q - p) * (i + 1) / n for i in range(n)]
            p = q
        return out

"""Lighter visual meshes (pipeline/sim/light_meshes.py): physics byte-identical to the full
meshes, frames close but cheaper (fewer faces), the decimation deterministic, bad values refused."""

import numpy as np
import pytest

from pipeline.core.errors import PipelineError
from pipeline.sim import light_meshes
from pipeline.sim.env import EnvConfig, TaskEnv


def _episode(env: TaskEnv, seed: int, steps: int):
    rng = np.random.default_rng(seed)
    env.reset(seed)
    states, frames = [], []
    for t in range(steps):
        env.step(rng.uniform(-1, 1, env.action_dim))
        states.append(env.state().tobytes() + env.proprio().tobytes())
        if t % 10 == 9:
            frames.append(env.render())
    return states, frames


@pytest.fixture(scope="module")
def can_envs():
    envs = {d: TaskEnv(EnvConfig(task="can", image_size=48, mesh_detail=d)) for d in (1.0, 0.1)}
    yield envs
    for env in envs.values():
        env.close()


def _faces(env: TaskEnv) -> int:
    m = env.sim.model._model
    return int(sum(m.mesh_facenum[i] for i in light_meshes.visual_only_meshes(m)))


@pytest.mark.slow
def test_physics_unchanged_frames_close(can_envs):
    full, light = (_episode(can_envs[d], seed=5, steps=40) for d in (1.0, 0.1))
    assert full[0] == light[0], "states or proprio differ: the light meshes reached the physics"
    for a, b in zip(full[1], light[1]):
        for cam in a:
            diff = np.abs(a[cam].astype(int) - b[cam].astype(int))
            assert 0 < diff.mean() < 12, (cam, diff.mean())  # changed, but the same scene


@pytest.mark.slow
def test_faces_cut_to_detail_and_collision_meshes_kept(can_envs):
    full, light = can_envs[1.0].sim.model._model, can_envs[0.1].sim.model._model
    ids = light_meshes.visual_only_meshes(light)
    assert ids == light_meshes.visual_only_meshes(full)
    assert _faces(can_envs[0.1]) < 0.2 * _faces(can_envs[1.0])
    kept = [i for i in range(full.nmesh) if i not in ids]
    assert kept, "the scene's collision meshes must be among the untouched ones"
    np.testing.assert_array_equal(full.mesh_facenum[kept], light.mesh_facenum[kept])
    # the can's textured visual mesh keeps its texture coordinates
    textured = [i for i in kept if full.mesh_texcoordadr[i] >= 0]
    np.testing.assert_array_equal(full.mesh_texcoordadr[textured], light.mesh_texcoordadr[textured])


@pytest.mark.slow
def test_decimation_is_deterministic(can_envs):
    other = TaskEnv(EnvConfig(task="can", image_size=48, mesh_detail=0.1))
    try:
        a, b = can_envs[0.1].sim.model._model, other.sim.model._model
        for field in ("mesh_vert", "mesh_face", "mesh_normal", "mesh_facenum"):
            assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), field
        assert _episode(can_envs[0.1], 7, 20)[1][-1]["agentview"].tobytes() == (
            _episode(other, 7, 20)[1][-1]["agentview"].tobytes()
        )
    finally:
        other.close()


@pytest.mark.parametrize("bad", [0.0, -0.5, 1.5])
def test_bad_detail_refused(bad):
    with pytest.raises(PipelineError, match=r"sim.mesh_detail must be in \(0, 1\]"):
        EnvConfig(task="can", mesh_detail=bad)
    with pytest.raises(ValueError, match="mesh detail"):
        light_meshes.simplify(None, bad)

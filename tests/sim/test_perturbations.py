import numpy as np
import pytest

from pipeline.core.errors import PipelineError
from pipeline.sim.perturbations import CameraBump, make_perturbation


def test_camera_bump_changes_agentview_only_and_undone_at_reset(lift_env):
    env = lift_env
    env.reset(3)
    cid = env.sim.model.camera_name2id("agentview")
    pos0 = env.sim.model.cam_pos[cid].copy()
    before = env.render()
    env.add_perturbation(make_perturbation("camera_bump", "lift"))
    np.testing.assert_allclose(env.sim.model.cam_pos[cid], pos0 + [0, 0, 0.10])
    after = env.render()
    changed = (np.abs(before["agentview"].astype(int) - after["agentview"]).max(axis=2) > 10).mean()
    assert changed > 0.05, changed
    np.testing.assert_array_equal(before["robot0_eye_in_hand"], after["robot0_eye_in_hand"])
    env.reset(3)
    np.testing.assert_allclose(env.sim.model.cam_pos[cid], pos0)
    np.testing.assert_array_equal(env.render()["agentview"], before["agentview"])


def test_bump_defaults_follow_paper():
    assert make_perturbation("camera_bump", "can").trigger_step == 15
    assert make_perturbation("camera_bump", "lift").trigger_step == 50
    assert isinstance(make_perturbation("camera_bump", "square", offset=[0, 0, 0.2]), CameraBump)


def test_dim_lights_undone(lift_env):
    env = lift_env
    env.reset(0)
    before = env.render()["agentview"]
    env.add_perturbation(make_perturbation("dim_lights", "lift"))
    assert env.render()["agentview"].mean() < before.mean() - 5
    env.reset(0)
    np.testing.assert_array_equal(env.render()["agentview"], before)


def test_unknown_perturbation():
    with pytest.raises(PipelineError, match="unknown perturbation"):
        make_perturbation("earthquake", "lift")
    with pytest.raises(PipelineError, match="bad options"):
        make_perturbation("camera_bump", "lift", wobble=1)

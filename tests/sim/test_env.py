import numpy as np
import pytest

from pipeline.core.errors import PipelineError
from pipeline.sim.env import EnvConfig
from pipeline.sim.tasks import ARM_PROPRIO_DIM


def test_same_seed_same_initial_state(lift_env):
    lift_env.reset(11)
    a = lift_env.state()
    lift_env.reset(12)
    b = lift_env.state()
    lift_env.reset(11)
    c = lift_env.state()
    np.testing.assert_array_equal(a, c)
    assert not np.allclose(a, b)


def test_frames_on_demand_upright_uint8(lift_env):
    lift_env.reset(0)
    frames = lift_env.render()
    assert set(frames) == {"agentview", "robot0_eye_in_hand"}
    for img in frames.values():
        assert img.dtype == np.uint8 and img.shape == (64, 64, 3)
    raw = lift_env.sim.render(64, 64, camera_name="agentview")
    np.testing.assert_array_equal(frames["agentview"], raw[::-1])
    # upright: in agentview the table (bright, low in the scene) fills the bottom rows,
    # the dark background the top ones
    img = frames["agentview"].astype(float).mean(axis=2)
    assert img[-10:].mean() > img[:5].mean()
    assert lift_env.proprio().shape == (ARM_PROPRIO_DIM,)


def test_bad_config_errors():
    with pytest.raises(PipelineError, match="unknown task"):
        EnvConfig(task="stack")
    with pytest.raises(PipelineError, match="image_size"):
        EnvConfig(task="lift", image_size=4)


def test_fast_render_settings_survive_reset(lift_env):
    """No multisampling and no reflections, also after resets (hard_reset=False keeps the context)."""
    import mujoco

    for seed in (0, 1):
        lift_env.reset(seed)
        ctx = lift_env.sim._render_context_offscreen
        assert ctx.con.offSamples == 0
        assert ctx.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] == 0
        assert lift_env.render()["agentview"].std() > 5  # still a real image

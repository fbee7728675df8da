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


EPISODE = """
import hashlib, sys
import numpy as np
import pipeline.sim.env as env_module
if sys.argv[1] == "stock":
    env_module._lighter_env_open = lambda: None  # robosuite as released
env = env_module.open_env(env_module.EnvConfig(task=sys.argv[2], image_size=32, max_steps=40))
digest, rng = hashlib.sha256(), np.random.default_rng(0)
for seed in (3, 4):
    env.reset(seed)
    for t in range(12):
        env.step(rng.uniform(-1, 1, env.action_dim).astype(np.float32))
        digest.update(env.state().tobytes() + env.proprio().tobytes())
        if t % 4 == 0:
            digest.update(b"".join(f.tobytes() for f in env.render().values()))
print(digest.hexdigest())
"""


@pytest.mark.parametrize("task", ["lift"])
def test_the_lighter_env_open_gives_stock_robosuites_bytes(task):
    """pipeline/sim/env.py skips two pieces of robosuite's env construction: seeded episodes'
    states, proprio and frames are byte-identical to stock robosuite's (separate processes:
    the skip patches robosuite's classes)."""
    import subprocess
    import sys

    from tests.conftest import ROOT, run_env

    got = {
        kind: subprocess.run(
            [sys.executable, "-c", EPISODE, kind, task], cwd=ROOT, env=run_env(), capture_output=True, text=True
        )
        for kind in ("stock", "light")
    }
    for kind, r in got.items():
        assert r.returncode == 0, (kind, r.stderr[-2000:])
    assert got["stock"].stdout == got["light"].stdout

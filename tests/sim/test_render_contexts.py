"""Several envs in one process (tests, notebooks, the in-process rollout path): dropping one
without close() must not corrupt another's frames. It did: MuJoCo freed the dropped env's
render context inside whichever GL context was current, another env's."""

import gc

import numpy as np

from pipeline.sim.env import EnvConfig, TaskEnv


def test_a_dropped_env_leaves_the_others_frames_intact():
    cfg = EnvConfig(task="lift", image_size=32, max_steps=40, cameras=("agentview",))
    a = TaskEnv(cfg)
    a.reset(0)
    ref = a.render()["agentview"]
    b = TaskEnv(cfg)
    b.reset(0)
    del a
    gc.collect()
    np.testing.assert_array_equal(b.render()["agentview"], ref)
    c = TaskEnv(cfg)
    c.reset(0)
    del b
    gc.collect()
    np.testing.assert_array_equal(c.render()["agentview"], ref)
    c.close()
    c.close()  # idempotent

import numpy as np

from pipeline.scores.SPARC import SPARC, sparc


def test_smooth_sinusoid_beats_jerky_signal():
    t = np.linspace(0, 0.75, 16)
    smooth = 1 + 0.5 * np.sin(2 * np.pi * 1.0 * t)
    jerky = smooth + 0.4 * np.sign(np.sin(2 * np.pi * 8 * t))
    s = sparc(np.stack([smooth, jerky]))
    assert s[0] > s[1]  # closer to 0 = smoother
    assert (s <= 0).all()


def test_score_is_minus_sparc_on_translation_speed():
    rng = np.random.default_rng(0)
    ramp = np.linspace(0.1, 0.5, 16)[None, :, None] * np.ones((1, 1, 7))
    noisy = ramp + rng.normal(0, 0.3, size=(1, 16, 7))
    m = SPARC(fs=20.0, dims=[0, 1, 2]).fit(
        np.zeros((2, 3)), np.zeros((2, 16, 7)), action_norm={"low": [-1.0] * 7, "high": [1.0] * 7}
    )
    scores = m.score(np.zeros((2, 3)), np.concatenate([ramp, noisy]).astype(np.float32))
    assert scores[1] > scores[0]

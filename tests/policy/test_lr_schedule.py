"""The policy's learning-rate schedule: warm-up, then a cosine down to an optional floor."""

import math

import pytest

from pipeline.policy.train import lr_lambda


def test_warm_up_is_linear_then_the_cosine_falls_to_zero():
    f = lr_lambda(10, 110)
    assert [f(s) for s in range(3)] == [0.1, 0.2, 0.3]
    assert f(10) == 1.0
    assert f(60) == pytest.approx(0.5)  # half-way down the cosine
    assert f(110) == 0.0 and f(500) == 0.0  # the end, and past it


def test_a_floor_of_zero_is_the_plain_cosine_to_the_bit():
    plain = lambda s: 0.5 * (1 + math.cos(math.pi * min((s - 10) / 100, 1.0)))  # noqa: E731
    f = lr_lambda(10, 110, 0.0)
    assert all(f(s) == plain(s) for s in range(10, 120))  # the stages' weights keep their bytes


def test_the_floor_keeps_the_warm_up_and_lifts_the_cosine():
    base, floored = lr_lambda(10, 110), lr_lambda(10, 110, 0.1)
    assert [floored(s) for s in range(11)] == [base(s) for s in range(11)]
    assert floored(60) == pytest.approx(0.1 + 0.9 * 0.5)
    assert floored(110) == pytest.approx(0.1)


@pytest.mark.parametrize("floor", [-0.1, 1.0, 1.5])
def test_a_floor_outside_0_1_is_refused_with_its_value(floor):
    with pytest.raises(ValueError, match=f"got {floor}"):
        lr_lambda(10, 110, floor)

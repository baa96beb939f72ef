"""Advantage estimators, value normalisation and the PPO clip, against hand computations."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mjswarm.learn.buffer import gae, rewards_to_go
from mjswarm.learn.normalizer import ValueNormalizer
from mjswarm.learn.ppo import clipped_surrogate


def test_rewards_to_go_hand_computed():
    g = 0.5
    r = np.array([1.0, 2.0, 3.0, 4.0], dtype=np.float32)
    d = np.array([0, 1, 0, 0], dtype=bool)  # episode ends after step 1
    boot = np.zeros(4, dtype=np.float32)
    out = rewards_to_go(r, d, boot, np.array(10.0), g)
    # step 3 continues into V(last) = 10; steps 0-1 are one finished episode
    np.testing.assert_allclose(out, [1 + 0.5 * 2, 2, 3 + 0.5 * (4 + 0.5 * 10), 4 + 0.5 * 10], rtol=1e-6)


def test_rewards_to_go_bootstraps_truncation():
    r = np.array([1.0, 1.0], dtype=np.float32)
    d = np.array([1, 0], dtype=bool)
    boot = np.array([8.0, 0.0], dtype=np.float32)  # V(final_obs) where step 0 was truncated
    out = rewards_to_go(r, d, boot, np.array(0.0), 0.9)
    np.testing.assert_allclose(out, [1 + 0.9 * 8, 1], rtol=1e-6)


def test_gae_hand_computed():
    g, lam = 0.9, 0.8
    r = np.array([1.0, 0.0, 2.0], dtype=np.float32)
    v = np.array([0.5, 1.0, 1.5], dtype=np.float32)
    d = np.array([0, 1, 0], dtype=bool)
    boot = np.array([0.0, 3.0, 0.0], dtype=np.float32)  # step 1 truncated, V(final) = 3
    last = np.array(2.0)
    d2 = 2 + g * 2.0 - 1.5
    d1 = 0 + g * 3.0 - 1.0
    d0 = 1 + g * 1.0 - 0.5
    a2, a1 = d2, d1
    a0 = d0 + g * lam * a1
    adv, ret = gae(r, v, d, boot, last, g, lam)
    np.testing.assert_allclose(adv, [a0, a1, a2], rtol=1e-6)
    np.testing.assert_allclose(ret, np.array([a0, a1, a2]) + v, rtol=1e-6)


def test_gae_with_lambda_one_equals_rewards_to_go_minus_values():
    rng = np.random.default_rng(0)
    r = rng.normal(size=(20, 3)).astype(np.float32)
    v = rng.normal(size=(20, 3)).astype(np.float32)
    d = rng.random((20, 3)) < 0.2
    boot = np.where(d, rng.normal(size=(20, 3)), 0).astype(np.float32)
    last = rng.normal(size=3)
    adv, _ = gae(r, v, d, boot, last, 0.99, 1.0)
    np.testing.assert_allclose(adv, rewards_to_go(r, d, boot, last, 0.99) - v, rtol=1e-4, atol=1e-5)


def test_value_normalizer_round_trip_and_stats():
    vn = ValueNormalizer(True)
    rng = np.random.default_rng(1)
    a, b = rng.normal(5, 3, 1000), rng.normal(-2, 1, 500)
    vn.update(torch.as_tensor(a))
    vn.update(torch.as_tensor(b))
    both = np.concatenate([a, b])
    assert float(vn.mean) == pytest.approx(both.mean(), rel=1e-9)
    assert float(vn.var) == pytest.approx(both.var(), rel=1e-9)
    x = torch.linspace(-10, 10, 7)
    torch.testing.assert_close(vn.denormalize(vn.normalize(x)), x)
    z = vn.normalize(torch.as_tensor(both, dtype=torch.float32))
    assert abs(float(z.mean())) < 1e-4 and float(z.std()) == pytest.approx(1.0, abs=1e-3)
    restored = ValueNormalizer()
    restored.load_state_dict(vn.state_dict())
    torch.testing.assert_close(restored.normalize(x), vn.normalize(x))
    off = ValueNormalizer(False)
    off.update(torch.as_tensor(a))
    torch.testing.assert_close(off.normalize(x), x)


@pytest.mark.parametrize(
    ("ratio", "adv", "has_grad"),
    [(1.5, 1.0, False), (0.5, -1.0, False), (1.1, 1.0, True), (0.9, -1.0, True), (1.5, -1.0, True), (0.5, 1.0, True)],
)
def test_ppo_clip_gradient(ratio: float, adv: float, has_grad: bool):
    """Outside 1 +- eps in the direction the advantage pushes, the objective has no gradient."""
    log_ratio = torch.tensor(np.log(ratio), dtype=torch.float64, requires_grad=True)
    obj, r = clipped_surrogate(log_ratio, torch.tensor(adv, dtype=torch.float64), 0.2)
    assert float(r.detach()) == pytest.approx(ratio)
    obj.backward()
    assert (log_ratio.grad.abs() > 0).item() == has_grad
    if has_grad and abs(ratio - 1) < 0.2:
        assert float(obj.detach()) == pytest.approx(ratio * adv)

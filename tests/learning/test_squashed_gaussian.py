"""The tanh-squashed Gaussian (learning/squashed_gaussian.py): log-density by the change of variables, checked
against a numerical density; normalisation; stability for large u; the exported mean policy."""

import pytest
import torch

from learning.networks import RunningNormalizer
from learning.squashed_gaussian import (
    LOG_STD_MAX,
    LOG_STD_MIN,
    SquashedGaussianActor,
    SquashedMeanPolicy,
    squashed_gaussian_log_prob,
    squashed_gaussian_sample,
)


def test_squashed_log_prob_matches_numerical_change_of_variables():
    mu = torch.tensor([[0.3, -1.2, 0.0]], dtype=torch.float64)
    log_std = torch.tensor([[-0.5, 0.4, 1.5]], dtype=torch.float64)
    a = torch.tensor([[0.6, -0.95, 0.999]], dtype=torch.float64)
    u = torch.atanh(a)
    analytic = squashed_gaussian_log_prob(u, mu, log_std).item()
    # Numerical density of a = tanh(u) from its CDF, P(A ≤ x) = Φ((atanh x − μ)/σ), by central differences.
    normal = torch.distributions.Normal(mu, log_std.exp())
    h = 1e-6
    cdf = lambda x: normal.cdf(torch.atanh(x))  # noqa: E731
    numeric = torch.log((cdf(a + h) - cdf(a - h)) / (2 * h)).sum().item()
    assert analytic == pytest.approx(numeric, abs=1e-4)
    # The reparameterised draw reports the same log-prob for the action it returns.
    noise = torch.randn(5, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    action, logp = squashed_gaussian_sample(mu.expand(5, 3), log_std.expand(5, 3), noise)
    u = mu + log_std.exp() * noise
    torch.testing.assert_close(action, torch.tanh(u))
    torch.testing.assert_close(logp, squashed_gaussian_log_prob(u, mu, log_std))


def test_squashed_density_integrates_to_one_and_is_stable_for_large_u():
    mu, log_std = torch.tensor([[0.7]], dtype=torch.float64), torch.tensor([[0.2]], dtype=torch.float64)
    a = torch.linspace(-1 + 1e-9, 1 - 1e-9, 200_001, dtype=torch.float64)[:, None]
    density = squashed_gaussian_log_prob(torch.atanh(a), mu, log_std).exp()
    assert torch.trapezoid(density, a[:, 0]).item() == pytest.approx(1.0, abs=1e-4)
    big = squashed_gaussian_log_prob(torch.tensor([[40.0]]), torch.tensor([[40.0]]), torch.tensor([[0.0]]))
    assert torch.isfinite(big).all()  # log(1 − tanh²) computed without forming 1 − tanh² = 0


def test_actor_bounds_log_std_and_the_mean_policy_is_tanh_of_mu():
    torch.manual_seed(0)
    actor = SquashedGaussianActor(4, 2, (8, 8))
    with torch.no_grad():
        actor.log_std.bias.fill_(50.0)
        _, log_std = actor(torch.zeros(3, 4))
        assert torch.all(log_std == LOG_STD_MAX)
        actor.log_std.bias.fill_(-50.0)
        assert torch.all(actor(torch.zeros(3, 4))[1] == LOG_STD_MIN)
        normalizer = RunningNormalizer(4)
        normalizer.update(torch.randn(100, 4) * 2 + 1)
        obs = torch.randn(5, 4)
        mu, _ = actor(normalizer(obs))
        torch.testing.assert_close(SquashedMeanPolicy(normalizer, actor)(obs), torch.tanh(mu))


def test_an_action_bound_scales_the_action_and_shifts_the_log_prob_by_its_log():
    mu, log_std = torch.tensor([[0.3, -1.2]]), torch.tensor([[-0.5, 0.4]])
    noise = torch.tensor([[0.7, -0.2]])
    a1, logp1 = squashed_gaussian_sample(mu, log_std, noise)
    bound = torch.tensor([0.5, 0.25])
    a, logp = squashed_gaussian_sample(mu, log_std, noise, bound)
    torch.testing.assert_close(a, a1 * bound)
    # density of b·tanh(u) is that of tanh(u) divided by b per dimension: log 0.5 + log 0.25 = log(1/8)
    assert (logp - logp1).item() == pytest.approx(-torch.log(torch.tensor(0.125)).item(), rel=1e-6)
    _, logp_scalar = squashed_gaussian_sample(mu, log_std, noise, 0.5)
    assert (logp_scalar - logp1).item() == pytest.approx(2 * 0.6931472, rel=1e-6)


def test_initial_std_and_bound_of_the_actor_and_its_exported_mean():
    torch.manual_seed(0)
    actor = SquashedGaussianActor(4, 2, (8, 8), bound=(0.5, 1.0), init_std=0.2)
    obs = torch.randn(6, 4) * 3
    mu, log_std = actor(obs)
    assert mu.abs().max() < 0.05 and (log_std.exp() - 0.2).abs().max() < 0.01
    a, _ = actor.sample(obs, torch.full((6, 2), 100.0))  # far in the tail: saturated at the bound
    torch.testing.assert_close(a, torch.tensor([0.5, 1.0]).expand(6, 2))
    normalizer = RunningNormalizer(4)
    torch.testing.assert_close(SquashedMeanPolicy(normalizer, actor)(obs), actor.mean_action(normalizer(obs)))
    assert "bound" not in actor.state_dict()  # set by the config: older weights load unchanged
    SquashedGaussianActor(4, 2, (8, 8)).load_state_dict(actor.state_dict())

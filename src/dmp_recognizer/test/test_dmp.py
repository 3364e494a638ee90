import numpy as np
import pytest

from dmp_recognizer.dmp import (
    Basis,
    DmpParameters,
    fit,
    fit_lwr,
    forcing_target,
    phase,
    reproduction_error,
    xi,
)

T = np.linspace(0.0, 10.0, 150)
SMOOTH = DmpParameters(n_basis=30, K=100.0, D=20.0, alpha=np.log(100), width=0.0, spacing='time')


def _letter():
    u = T / T[-1]
    s = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5  # minimum-jerk timing: starts and ends at rest, as a hand does
    return np.column_stack([np.sin(2 * np.pi * s) + s, 1.5 * s ** 2 - 0.4 * np.sin(3 * np.pi * s)])


@pytest.mark.parametrize('method, bound', [('lwr', 0.02), ('least_squares', 0.02), ('trajectory', 0.005)])
def test_reproduction_error_is_small_on_a_known_trajectory(method, bound):
    x = _letter()
    dmp = fit(T, x, SMOOTH, method)
    _, rep = dmp.reproduce(T)
    err = reproduction_error(x, rep)
    assert np.all(err < bound), err
    np.testing.assert_allclose(rep[0], x[0])


def test_more_gaussians_reproduce_better():
    x = _letter()
    errors = []
    for n in (5, 10, 20, 40):
        p = DmpParameters(n_basis=n, K=100.0, D=20.0, alpha=np.log(100), width=0.0, spacing='time')
        errors.append(reproduction_error(x, fit_lwr(T, x, p).reproduce(T)[1]).mean())
    assert errors == sorted(errors, reverse=True)


def test_goal_change_zooms_the_movement_about_its_start():
    """With forcing scaled by (g - x0) the system is linear in (x - x0): a new goal scales the letter."""
    x = _letter()
    dmp = fit_lwr(T, x, SMOOTH)
    _, base = dmp.reproduce(T)
    for factor in (0.75, 1.5):
        goal = dmp.x0 + factor * (dmp.goal - dmp.x0)
        _, zoomed = dmp.reproduce(T, goal=goal)
        np.testing.assert_allclose(zoomed - dmp.x0, factor * (base - dmp.x0), atol=1e-9)


def test_start_change_and_temporal_scaling():
    x = _letter()
    dmp = fit_lwr(T, x, SMOOTH)
    _, base = dmp.reproduce(T)
    x0 = dmp.x0 - np.array([0.2, 0.0])
    _, moved = dmp.reproduce(T, x0=x0)
    np.testing.assert_allclose(moved[0], x0)
    np.testing.assert_allclose(moved[-1], base[-1], atol=0.05)  # still converges to the goal
    t_slow = T * 1.2
    _, slow = dmp.reproduce(t_slow, tau=dmp.tau * 1.2)
    np.testing.assert_allclose(slow, base, atol=1e-9)  # same path, 1.2 times the duration


def test_lwr_weights_equal_the_closed_form():
    """Thesis eq. 15, written with the explicit diagonal matrices Gamma_i."""
    x = _letter()
    p = DmpParameters(n_basis=9, K=50.0, D=14.0, alpha=1.0, width=3.5, spacing='phase', amplitude='goal')
    dmp = fit_lwr(T, x, p)
    s = phase(T, T[-1], p.alpha)
    psi = Basis.make(p).activations(s)
    f = forcing_target(T, x, p)
    zeta = xi(s, x[0], x[-1], p)
    for k in range(2):
        for i in range(p.n_basis):
            gamma = np.diag(psi[:, i])
            w = (zeta[:, k] @ gamma @ f[:, k]) / (zeta[:, k] @ gamma @ zeta[:, k])
            assert dmp.weights[i, k] == pytest.approx(w, rel=1e-10)


def test_degenerate_goal_equal_to_start_gives_finite_weights():
    x = _letter()
    x[:, 1] -= np.linspace(0, 1, len(T)) * (x[-1, 1] - x[0, 1])  # y ends where it starts
    assert x[-1, 1] == pytest.approx(x[0, 1])
    p = DmpParameters(amplitude='goal')
    dmp = fit_lwr(T, x, p)
    assert np.all(np.isfinite(dmp.weights))
    assert np.all(np.isfinite(dmp.reproduce(T)[1]))


def test_stiff_thesis_parameters_integrate_stably():
    x = _letter()
    dmp = fit_lwr(T, x, DmpParameters())
    rep = dmp.reproduce(T)[1]
    assert np.all(np.isfinite(rep)) and np.max(np.abs(rep)) < 10


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match='spacing'):
        DmpParameters(spacing='log')
    with pytest.raises(ValueError, match='unknown fit method'):
        fit(T, _letter(), SMOOTH, 'magic')

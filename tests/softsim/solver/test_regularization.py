"""The Hessian regularisation strategies: modes, and the first-iteration setting as a strategy
option (the robot used to flip a flag on the solver)."""
import pytest

from _solver_helpers import cantilever

from softsim.solver.regularization import Regularization


def test_an_unknown_mode_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="hessian must be 'auto', 'exact', 'projected' or 'shift', got 'newton'"):
        Regularization("newton")


def test_using_sets_the_first_iteration_option_for_the_block_and_restores_it_on_error():
    reg = Regularization("auto")
    with pytest.raises(RuntimeError):
        with reg.using(regularize_first_iteration=True):
            assert reg.regularize_first_iteration
            raise RuntimeError("solve failed")
    assert reg.regularize_first_iteration is False


@pytest.mark.parametrize("first", [False, True])
def test_regularizing_the_first_iteration_skips_its_exact_factorization(first):
    scene = cantilever((8, 2, 2))
    newton = scene.static_solver.newton
    calls = []
    factorize = newton.linear.factorize

    def counted(K, pattern_id, indefinite=False):
        calls.append(indefinite)
        return factorize(K, pattern_id, indefinite=indefinite)

    newton.linear.factorize = counted
    with newton.regularization.using(regularize_first_iteration=first):
        result = scene.solve_static()
    assert result.converged
    # one factorisation per iteration: the first one is of the projected matrix when asked
    assert len(calls) == result.iterations
    assert result.projected_iterations == (1 if first else 0)

"""Fixtures of the material tests: every model, and its evaluator on stacks of F."""
import pytest

from _material_helpers import model_evaluator
from softsim.material import MODELS


@pytest.fixture(params=sorted(MODELS))
def model_name(request):
    return request.param


@pytest.fixture
def evaluate(model_name):
    return model_evaluator(model_name)



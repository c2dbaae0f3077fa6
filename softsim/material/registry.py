"""The registry of constitutive models: name -> model, and the capabilities each model declares.

A model is a module (or any object) with three Taichi functions ``energy_density(F, mu, lam)``,
``first_piola(F, mu, lam)`` and ``stress_derivative(F, mu, lam)`` (9×9, row-major flattening of
F; Lamé parameters in Pa, energy density in J/m³, stress in Pa) and one boolean attribute per
entry of :data:`CAPABILITIES`:

``supports_inversion``
    Ψ, P and ∂P/∂F stay finite and meaningful for inverted elements (det F ≤ 0). Without it the
    body raises :class:`~softsim.errors.InvertedElementError` on an inverted element and Newton's
    line search backs off from steps that invert one.
``has_analytic_eigensystem``
    The model knows in closed form which elements have an indefinite ∂P/∂F, through a NumPy
    function ``indefinite_elements(F, mu, lam) -> (m,) bool`` (F (m, 3, 3), μ and λ (m,) Pa).
    The per-element SPD projection then eigen-decomposes only those elements; without it every
    element is decomposed.

:func:`SoftBody <softsim.body.SoftBody>` reads these flags; it never switches on a model's name.
"""
from . import corotational, linear_elastic, neohookean

#: Capability flags every model must declare (as bools).
CAPABILITIES = ("supports_inversion", "has_analytic_eigensystem")
#: The Taichi functions every model must provide.
FUNCTIONS = ("energy_density", "first_piola", "stress_derivative")

#: name -> model (module or object with :data:`FUNCTIONS` and :data:`CAPABILITIES`).
MODELS = {}


def _check(name, model):
    missing = [f for f in FUNCTIONS if not callable(getattr(model, f, None))]
    if missing:
        raise ValueError(f"material model {name!r} lacks the function(s) {', '.join(missing)}; a model "
                         f"provides {', '.join(FUNCTIONS)} (Taichi functions of F, mu, lam)")
    undeclared = [c for c in CAPABILITIES if not isinstance(getattr(model, c, None), bool)]
    if undeclared:
        raise ValueError(f"material model {name!r} does not declare the capability flag(s) "
                         f"{', '.join(undeclared)} (each must be True or False)")
    if model.has_analytic_eigensystem and not callable(getattr(model, "indefinite_elements", None)):
        raise ValueError(f"material model {name!r} declares has_analytic_eigensystem but has no "
                         "indefinite_elements(F, mu, lam) function")


def register_model(name: str, model, replace: bool = False):
    """Register a constitutive model under ``name`` (usable as ``Material(..., model=name)``).

    Raises
    ------
    ValueError
        If the model lacks one of :data:`FUNCTIONS`, does not declare every flag of
        :data:`CAPABILITIES` as a bool, or the name is taken (unless ``replace``).
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"material model name must be a non-empty string, got {name!r}")
    if name in MODELS and not replace:
        raise ValueError(f"material model {name!r} is already registered (pass replace=True)")
    _check(name, model)
    MODELS[name] = model


def unregister_model(name: str):
    """Remove a model added with :func:`register_model`."""
    MODELS.pop(name, None)


def get_model(name: str):
    """The model registered under ``name``; ``ValueError`` listing the registered names otherwise."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown material model {name!r}; expected one of {sorted(MODELS)}") from None


def capabilities(name: str) -> dict:
    """The capability flags of a registered model, e.g. ``{"supports_inversion": True, ...}``."""
    model = get_model(name)
    return {c: getattr(model, c) for c in CAPABILITIES}


register_model("stable_neo_hookean", neohookean)
register_model("corotational", corotational)
register_model("linear_elastic", linear_elastic)

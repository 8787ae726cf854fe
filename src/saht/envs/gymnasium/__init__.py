"""``gym:ID``: any Gymnasium environment with a continuous (``Box``) action space as an SGIM-SAHT setup.

The adapter :class:`GymnasiumEnvironment` turns a Gymnasium environment into a saht
:class:`~saht.envs.Environment` without writing a class (``docs/environments/gymnasium.md``):

* **primitives**: a primitive π_θ is a parametrised open-loop action sequence over ``steps``
  environment steps (:class:`PrimitiveForm`: :class:`RBFSequence`, the default "dmp" form,
  :class:`ConstantAction`, :class:`PiecewiseLinear`), clipped to the action space; a complex
  policy runs its primitives one after the other without resetting;
* **outcome subspaces** Ω_i are named parts of what the environment shows
  (:class:`OutcomeExtractor`): slices or keys of the observation (Dict observations such as
  ``achieved_goal`` included) or of ``info``, sums and differences of them, or a user's function
  ``(obs, info) -> vector``; their boxes are given, or estimated once from random rollouts with a
  fixed seed (:func:`estimate_bounds`) and recorded in :meth:`~GymnasiumEnvironment.get_config`;
* **test goals** per subspace are outcomes reached by random policies from a stream of their own
  (:func:`spread_subset` keeps a set that covers what they reach), or given by the user.

``saht.make("gym:Pendulum-v1", steps=50)`` and ``saht run --env gym:Pendulum-v1 --env-param
steps=50`` build it through the registry's ``gym`` family. Gymnasium itself is imported only when
an environment is built, so this package (and the family) exist without the optional extra
``saht[gymnasium]``. Its modules: :mod:`~saht.envs.gymnasium.primitives` (the primitive forms),
:mod:`~saht.envs.gymnasium.outcomes` (outcome specifications, bounds, test goals) and
:mod:`~saht.envs.gymnasium.environment` (the adapter and the ``gym`` family).
"""

from saht.envs.gymnasium.environment import (
    FAMILY_DESCRIPTION,
    INSTALL_HINT,
    GymnasiumEnvironment,
    gym_env_spec,
)
from saht.envs.gymnasium.outcomes import (
    OutcomeExtractor,
    OutcomeFunction,
    OutcomeKeyError,
    estimate_bounds,
    spread_subset,
)
from saht.envs.gymnasium.primitives import (
    PRIMITIVE_FORMS,
    ConstantAction,
    PiecewiseLinear,
    PrimitiveForm,
    RBFSequence,
)

__all__ = [
    "FAMILY_DESCRIPTION",
    "INSTALL_HINT",
    "PRIMITIVE_FORMS",
    "ConstantAction",
    "GymnasiumEnvironment",
    "OutcomeExtractor",
    "OutcomeFunction",
    "OutcomeKeyError",
    "PiecewiseLinear",
    "PrimitiveForm",
    "RBFSequence",
    "estimate_bounds",
    "gym_env_spec",
    "spread_subset",
]

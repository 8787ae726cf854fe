"""saht: intrinsically motivated strategic learning of sequences of motor policies (SGIM-SAHT).

Implements the SGIM-SAHT architecture, its two published implementations SGIM-PB and CHIME,
their baselines (SAGG-RIAC, SGIM-ACTS, IM-PB, random exploration) and the unified SGIM-SAHT.
"""

from saht._version import __version__
from saht.api import LoadedRun, load, run
from saht.envs import Environment, check_environment, make
from saht.spaces import Box

__all__ = ["Box", "Environment", "LoadedRun", "check_environment", "load", "make", "run", "__version__"]

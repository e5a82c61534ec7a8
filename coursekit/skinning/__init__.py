"""Mesh skinning: rigid bind, linear blend skinning (the skinning equation) and dual quaternion skinning.

One module per method; everything is re-exported here, so ``ck.skinning.lbs`` is the public name.
"""

# Modules first: the function dqs, star-imported below, then shadows the submodule of the same name.
from . import weights as _w, linear as _l, dqs as _d
from .weights import *  # noqa: F401,F403
from .linear import *  # noqa: F401,F403
from .dqs import *  # noqa: F401,F403

__all__ = [*_w.__all__, *_l.__all__, *_d.__all__]

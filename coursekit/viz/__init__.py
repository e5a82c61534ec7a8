"""Figures and scenes: matplotlib everywhere, pyvista for 3D where VTK can render off screen.

Every module here imports pyvista only inside the functions that need it, so ``ck.viz`` is cheap.
Interactive apps, one per chapter, are in :mod:`coursekit.viz.widgets`.
"""

from .render import *  # noqa: F401,F403
from .skeleton import *  # noqa: F401,F403
from .sprites import *  # noqa: F401,F403
from .skinning import *  # noqa: F401,F403
from .ik import *  # noqa: F401,F403
from .dq import *  # noqa: F401,F403
from . import widgets  # noqa: F401

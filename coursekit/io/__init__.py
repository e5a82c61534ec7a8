"""Readers and a writer for skinned characters: glTF 2.0 (``.gltf``, ``.glb``) and Doom 3 MD5."""

from .gltf import *  # noqa: F401,F403
from .gltf_writer import *  # noqa: F401,F403
from .md5 import *  # noqa: F401,F403
from . import gltf as _a, gltf_writer as _b, md5 as _c

__all__ = [*_a.__all__, *_b.__all__, *_c.__all__]

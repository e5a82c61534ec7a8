r"""The GPU rung of skinning: LBS and DQS as GLSL vertex shaders, read back with transform feedback.

A game skins in the vertex shader: the mesh (positions, four joint indices and four weights per vertex)
stays in GPU memory, each frame uploads only the joints' transforms, and every vertex runs the shader in
parallel. Here the shader's output is captured with **transform feedback** instead of being drawn, so it
can be compared with numpy's :func:`~coursekit.skinning.lbs` and :func:`~coursekit.skinning.dqs`.

Data layout (the interface every skinning shader here, shipped or a student's, implements):

- attributes ``in vec3 position``, ``in ivec4 joints``, ``in vec4 weights`` (up to 4 influences a
  vertex, as in engines; fewer are padded with weight 0);
- ``uniform sampler2D bones``, a float texture with one row of texels per joint, read with
  ``texelFetch``: for LBS texel ``(c, n)`` is row ``c`` (0..2) of :math:`S_n`'s 3x4 block; for DQS
  texel ``(0, n)`` is the real part and ``(1, n)`` the dual part of :math:`\hat Q_n`, each in GLSL's
  ``(x, y, z, w)`` order, ``w`` the scalar;
- the result in ``out vec3 skinned``.

The GPU computes in float32, so it agrees with numpy's float64 to float32 precision:
:data:`GPU_RTOL`, relative to the skinned mesh's bounding-box diagonal.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DualQuaternionError, SkinError
from ..skinning.contract import check_influences, check_points, check_skin
from ..skinning.dqs import skin_dual_quaternions
from ..skinning.weights import WEIGHT_SUM_ATOL
from .context import context, use_placeholder_framebuffer
from .shaders import compile_shader, shader_source

__all__ = ["GPUSkinner", "skin_on_gpu", "bone_texels", "GPU_METHODS", "GPU_RTOL", "MAX_INFLUENCES"]

#: The skinning methods with a shader.
GPU_METHODS = ("lbs", "dqs")
#: Influences per vertex the shaders take (one ivec4 and one vec4 attribute).
MAX_INFLUENCES = 4
#: How far the GPU's float32 result may be from numpy's, as a fraction of the bounding-box diagonal
#: (float32's epsilon is 1.2e-7; a few dozen roundings in the blend and the transform stay below this).
GPU_RTOL = 1e-5


def _method(method: str) -> str:
    if method not in GPU_METHODS:
        raise SkinError(f"method={method!r}: the GPU rung has shaders for {', '.join(map(repr, GPU_METHODS))}")
    return method


class GPUSkinner:
    """A mesh held in GPU buffers, skinned per frame by a vertex shader (:meth:`skin`).

    Parameters
    ----------
    method : {"lbs", "dqs"}
    vertices : (v, 3) float
    joints : (v, k) int, k <= 4
    weights : (v, k) float
    joint_count : int
        How many skin matrices the frames will give (the indices are checked against it).
    source : str, optional
        GLSL of the vertex shader to run instead of the shipped one (same interface: see the module
        docstring); compiled with :func:`~coursekit.gpu.compile_shader`, so bad GLSL raises
        :class:`~coursekit.errors.ShaderError` with the driver's log.
    normalize : bool
        Rescale weight rows to sum to 1 instead of rejecting them.

    Raises
    ------
    ShapeError, WeightsError, SkinError
        As the numpy path's contract; more than 4 influences a vertex is a :class:`SkinError`.
    BackendError
        No OpenGL context.
    """

    def __init__(
        self,
        method: str,
        vertices: ArrayLike,
        joints: ArrayLike,
        weights: ArrayLike | None,
        joint_count: int,
        *,
        source: str | None = None,
        normalize: bool = False,
        atol: float = WEIGHT_SUM_ATOL,
    ):
        self.method = _method(method)
        V = check_points(vertices)
        J, W = check_influences(joints, weights, int(joint_count), len(V), normalize=normalize, atol=atol)
        k = J.shape[1]
        if k > MAX_INFLUENCES:
            raise SkinError(
                f"joints: {k} influences a vertex; the GPU shaders take up to {MAX_INFLUENCES}, as engines do "
                "(keep the strongest four: coursekit.skinning.top_k_weights(joints, weights, 4))"
            )
        ctx = context()
        self._ctx = ctx
        self._made_with = (method, V, J, W, int(joint_count), source)
        self.count = len(V)
        self.joint_count = int(joint_count)
        J4 = np.zeros((len(V), MAX_INFLUENCES), dtype=np.int32)
        W4 = np.zeros((len(V), MAX_INFLUENCES), dtype=np.float32)
        J4[:, :k], W4[:, :k] = J, W
        self.program = compile_shader(source if source is not None else shader_source(f"{method}.vert"),
                                      varyings=["skinned"])
        self._buffers = [ctx.buffer(np.ascontiguousarray(V, dtype=np.float32)), ctx.buffer(J4), ctx.buffer(W4)]
        content = [(b, fmt, name) for b, fmt, name in zip(self._buffers, ("3f", "4i", "4f"), ("position", "joints", "weights"))
                   if name in self.program]  # a shader may not read them all (the driver drops what is unused)
        self.vao = ctx.vertex_array(self.program, content)
        self.output = ctx.buffer(reserve=max(1, len(V)) * 12)
        self.texture: Any = None
        if "bones" in self.program:
            self.program["bones"] = 0

    def _bones(self, skin: ArrayLike) -> np.ndarray:
        """The texture's texels for one frame (:func:`bone_texels`), one row a joint of the mesh."""
        texels = bone_texels(skin, self.method)
        if len(texels) != self.joint_count:
            raise SkinError(f"skin: {len(texels)} skin matrices for a mesh skinned to {self.joint_count} joints; "
                            "give one per joint")
        return texels

    def skin(self, skin: ArrayLike) -> np.ndarray:
        """Skinned positions of one frame.

        Parameters
        ----------
        skin : (j, 4, 4) float
            :math:`S = K B`, rigid for DQS (or ``(j, 8)`` unit dual quaternions).

        Returns
        -------
        positions : (v, 3) float64
            The GPU's float32 results, within :data:`GPU_RTOL` of numpy's.

        Raises
        ------
        SkinError, MatrixError, DualQuaternionError
            Bad skin matrices (as the numpy path), or a DQS vertex whose blend cancels.
        """
        import moderngl

        texels = self._bones(skin)
        ctx = context()
        if ctx is not self._ctx:  # the context was lost and made again (coursekit.gpu.context): rebuild on it
            method, V, J, W, joints, source = self._made_with
            self.__init__(method, V, J, W, joints, source=source)  # type: ignore[misc]
            ctx = self._ctx
        j, width = texels.shape[:2]
        if self.texture is None or self.texture.size != (width, j):
            if self.texture is not None:
                self.texture.release()
            limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
            if j > limit:
                raise SkinError(f"skin: {j} joints; this GPU's textures hold at most {limit} rows")
            self.texture = ctx.texture((width, j), 4, dtype="f4")
            self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.texture.write(texels)
        self.texture.use(0)
        if self.count:
            use_placeholder_framebuffer()
            self.vao.transform(self.output, mode=moderngl.POINTS, vertices=self.count)
        out = np.frombuffer(self.output.read(size=self.count * 12), dtype=np.float32).reshape(-1, 3).astype(np.float64)
        bad = ~np.isfinite(out).all(axis=1)
        if bad.any():  # the shader cannot raise: a blend that cancels comes back as NaN or infinity
            v = int(np.flatnonzero(bad)[0])
            raise DualQuaternionError(
                f"vertex {v}: the GPU's skinned position is not finite (a blended dual quaternion with a zero real "
                "part: its influences cancel); check its weights"
            )
        return out

    def release(self) -> None:
        """Free the GPU buffers now (they are freed with the context otherwise)."""
        for obj in [self.vao, self.output, *self._buffers, self.texture, self.program]:
            if obj is not None:
                obj.release()
        self.texture = None

    def __enter__(self) -> GPUSkinner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def bone_texels(skin: ArrayLike, method: str) -> np.ndarray:
    r"""One frame's bone data as the shaders read it: ``(j, 3, 4)`` for LBS, ``(j, 2, 4)`` for DQS, float32.

    LBS: rows 0..2 of each :math:`S_n = K_n B_n` (the last row is always ``0 0 0 1``). DQS: each
    :math:`\hat Q_n`'s real part, then its dual part, as ``(x, y, z, w)`` (GLSL's ``vec4`` order; the
    sign as :func:`coursekit.skinning.dqs.skin_dual_quaternions` gives it, the shader's sign check does
    the rest). The same layout feeds chapter 10's texture and the page's WebGL view.

    Parameters
    ----------
    skin : (j, 4, 4) float
        Skinning matrices, rigid for DQS (or ``(j, 8)`` unit dual quaternions).
    method : {"lbs", "dqs"}
    """
    if method == "lbs":
        texels = check_skin(skin)[:, :3, :]
    else:
        dq, _ = skin_dual_quaternions(skin)
        texels = np.stack([dq[:, [1, 2, 3, 0]], dq[:, [5, 6, 7, 4]]], axis=1)
    return np.ascontiguousarray(texels, dtype=np.float32)


def skin_on_gpu(
    method: str,
    vertices: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    source: str | None = None,
    normalize: bool = False,
) -> np.ndarray:
    """Skin a mesh once on the GPU: ``"lbs"`` or ``"dqs"`` (with the sign check), or a vertex shader of your own.

    Parameters
    ----------
    method : {"lbs", "dqs"}
    vertices : (v, 3) float
    joints : (v, k) int, k <= 4
    weights : (v, k) float
    skin : (j, 4, 4) float
        Skinning matrices :math:`S = K B` (rigid for DQS), or ``(j, 8)`` unit dual quaternions for DQS.
    source : str, optional
        GLSL to run instead of the shipped ``{method}.vert`` (same interface; see the module docstring).
    normalize : bool
        Rescale weight rows to sum to 1.

    Returns
    -------
    positions : (v, 3) float64
        Within :data:`GPU_RTOL` of the bounding-box diagonal of numpy's result.

    Raises
    ------
    BackendError
        No OpenGL context here (the message names what is missing and the fix).
    ShaderError
        ``source`` does not compile or link (the driver's log, with line numbers).
    SkinError, MatrixError, ShapeError, WeightsError, DualQuaternionError
        Bad input, as for the numpy path (checked in the same order: skin, points, influences).
    """
    _method(method)
    S = check_skin(skin, dual_quaternions=method == "dqs")
    with GPUSkinner(method, vertices, joints, weights, len(S), source=source, normalize=normalize) as gpu:
        return gpu.skin(S)

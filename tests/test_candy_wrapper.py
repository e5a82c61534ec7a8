"""The candy-wrapper effect, measured on the two-bone cylinder: LBS's middle ring shrinks as
|cos(theta/2)| and its volume drops, DQS keeps both; a bend collapses LBS's joint and makes DQS bulge;
past 180 degrees DQS flips the short way round."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coursekit as ck
from coursekit.viz import dq as V


@pytest.fixture(scope="module")
def tube():
    return V.candy_tube(rings_per_bone=8, segments=24)


def test_mesh_volume_of_known_solids():
    P, F, _ = ck.data.box_mesh([0, 0, 0], [1, 2, 3])
    assert math.isclose(V.mesh_volume(P, V.outward_faces(P, F)), 6.0, rel_tol=1e-12)
    assert math.isclose(V.mesh_volume(P + 5.0, V.outward_faces(P, F)), 6.0, rel_tol=1e-12)  # origin-free
    assert math.isclose(V.mesh_volume(P, V.outward_faces(P, F)[:, ::-1]), -6.0, rel_tol=1e-12)
    n, r, length = 24, 0.5, 4.0
    P, F, _ = ck.data.tube_mesh([0, 0, 0], [length, 0, 0], r, 9, n, caps=True)
    prism = 0.5 * n * r * r * math.sin(2 * math.pi / n) * length  # the polygonal cylinder, exactly
    assert math.isclose(V.mesh_volume(P, V.outward_faces(P, F)), prism, rel_tol=1e-12)


def test_lbs_middle_ring_radius_is_cos_half_angle_and_dqs_keeps_it(tube):
    deg = np.linspace(0, 180, 13)
    m = V.candy_measure(tube, deg, "twist")
    np.testing.assert_allclose(m.lbs_radius, np.abs(np.cos(np.radians(deg) / 2)), atol=1e-12)
    np.testing.assert_allclose(m.dqs_radius, 1.0, atol=1e-12)
    assert m.lbs_radius[-1] < 1e-12  # the candy wrapper: the ring collapses onto the axis


def test_twist_volume_lbs_loses_dqs_keeps(tube):
    m = V.candy_measure(tube, [0, 90, 180], "twist")
    np.testing.assert_allclose([m.lbs_volume[0], m.dqs_volume[0]], 1.0, atol=1e-12)
    assert np.all(np.diff(m.lbs_volume) < 0)
    assert m.lbs_volume[-1] < 0.7
    assert np.all(m.dqs_volume > 0.97)
    # DQS twists rings rigidly; what it loses is the mesh's facets shearing, so finer meshes lose less
    fine = V.candy_measure(V.candy_tube(rings_per_bone=16, segments=32), [180], "twist")
    assert abs(1 - fine.dqs_volume[0]) < abs(1 - m.dqs_volume[-1])
    assert fine.lbs_volume[0] < 0.7


def test_bend_collapses_lbs_at_the_joint_and_bulges_dqs(tube):
    m = V.candy_measure(tube, [90.0], "bend")
    # the joint ring, weights 1/2 and 1/2: LBS averages v and R v, which is cos(45 deg) of r in the bend plane
    assert math.isclose(m.lbs_radius[0], math.cos(math.radians(45)), rel_tol=1e-12)
    assert math.isclose(m.dqs_radius[0], 1.0, rel_tol=1e-12)
    assert m.lbs_min[0] < 0.75  # caves in on the outside of the bend
    assert m.dqs_min[0] > 0.999  # never caves in ...
    assert m.dqs_max[0] > 1.05  # ... but bulges
    assert m.dqs_volume[0] > m.lbs_volume[0]


def test_past_180_degrees_dqs_flips_the_short_way(tube):
    deg, lbs_angle, dqs_angle = V.ring_twist_angles(tube, [0, 60, 170, 179, 181, 190, 300, 360])
    expected = np.where(deg < 180, deg / 2, deg / 2 - 180)
    np.testing.assert_allclose(dqs_angle, expected, atol=1e-9)
    # LBS turns the same way, but its ring went through zero radius on the way
    np.testing.assert_allclose(lbs_angle, expected, atol=1e-9)


def test_dqs_ring_points_stay_on_their_circle_at_every_angle(tube):
    prim = tube.primitives[0]
    for deg in (45, 135, 200, 300):
        S = V.joint_skin(tube, math.radians(deg), "twist")
        D = ck.skinning.dqs(prim.positions, prim.joints, prim.weights, S)
        np.testing.assert_allclose(np.hypot(D[:, 1], D[:, 2]), np.hypot(prim.positions[:, 1], prim.positions[:, 2]), atol=1e-12)
        np.testing.assert_allclose(D[:, 0], prim.positions[:, 0], atol=1e-12)


def test_figures_draw():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = V.candy_measure(degrees=np.linspace(0, 180, 7))
    for fig in (V.plot_candy_sweep(m, mark=90), V.plot_twist_flip(), V.plot_candy_meshes(120, "bend"),
                V.plot_complex_rotation(), V.plot_dual_derivative(lambda x: ck.numbers.sin(x) * x, 1.0)):
        assert fig.axes
        plt.close(fig)


def test_chapter_09_app_updates_headless():
    from coursekit.viz.widgets import ch09

    app = ch09.candy_wrapper_app(backend="matplotlib")
    first = app.view.value
    assert app.backend == "matplotlib" and first and app.plot.value
    assert "LBS <b>0.259</b>" in app.readout.value  # 150 degrees: |cos 75 deg|
    app.angle.value = 200.0
    assert "Past 180" in app.readout.value and app.view.value != first
    app.motion.value = "bend"
    assert app.angle.max == 120 and app.angle.value == 120
    app.angle.value = 90.0
    assert "LBS <b>0.707</b>, DQS <b>1.000</b>" in app.readout.value


def test_chapter_08_playground_headless():
    from coursekit.viz.widgets import ch08

    app = ch08.dual_playground("x**3 - 2*x", 2.0)
    assert "f'(2) = <b>10</b>" in app.result.value and app.image.value
    app.expression.value = "__import__('os')"
    assert "unknown name" in app.result.value
    app.expression.value = "log(x)"
    app.x.value = -1.0
    assert "NumberError" in app.result.value
    f = ch08.evaluate_expression("x^2 * sin(x)")
    value, slope = ck.numbers.derivative(f, 1.3)
    assert math.isclose(slope, 2 * 1.3 * math.sin(1.3) + 1.3**2 * math.cos(1.3), rel_tol=1e-14)

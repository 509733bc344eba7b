"""Landmark measurement geometry and triangulation against independent constructions."""

import numpy as np

from slamnav.mapping import geometry as geom
from slamnav.mapping.triangulate import max_parallax, triangulate_rays


def test_range_bearing_round_trip_and_jacobian():
    rng = np.random.default_rng(0)
    p = rng.normal(0, 50, (20, 3))
    z = geom.point_s_to_rb(p)
    np.testing.assert_allclose(geom.rb_to_point_s(z), p, atol=1e-9)
    # the documented definition: az = atan2(y, x), el up positive (z down)
    np.testing.assert_allclose(z[:, 1], np.arctan2(p[:, 1], p[:, 0]))
    np.testing.assert_allclose(np.sin(z[:, 2]) * z[:, 0], -p[:, 2], atol=1e-9)
    h = 1e-6
    for zi in z[:5]:
        num = np.stack([(geom.rb_to_point_s(zi + e) - geom.rb_to_point_s(zi - e)) / (2 * h)
                        for e in np.eye(3) * h], -1)
        np.testing.assert_allclose(geom.rb_jacobian(zi), num, atol=1e-5)


def test_pixel_ray_reprojects():
    ray = geom.pixel_ray_s(np.array([100.0, 400.0]), 800.0, 700.0, 320.0, 240.0)
    np.testing.assert_allclose(geom.project_pixel(ray * 37.0, 800.0, 700.0, 320.0, 240.0), [100.0, 400.0])


def test_triangulation_exact_and_degenerate():
    x = np.array([10.0, -5.0, 3.0])
    c = np.array([[0.0, 0.0, 0.0], [2.0, 1.0, 0.0], [4.0, -1.0, 0.5]])
    d = (x - c) / np.linalg.norm(x - c, axis=1, keepdims=True)
    np.testing.assert_allclose(triangulate_rays(c, d), x, atol=1e-9)
    assert max_parallax(d) > 0.1
    # parallel rays: no intersection
    assert triangulate_rays(c[:2], np.array([[1.0, 0, 0], [1.0, 0, 0]])) is None
    # point behind the cameras
    assert triangulate_rays(c, -d) is None


def test_thin_by_interval_per_landmark():
    from slamnav.mapping.select import thin_by_interval
    t = np.array([0.0, 0.0, 0.2, 0.4, 1.0, 1.1, 2.5])
    ids = np.array([1, 2, 1, 2, 1, 2, 1])
    keep = thin_by_interval(t, ids, 1.0)
    np.testing.assert_array_equal(keep, [True, True, False, False, True, True, True])
    assert thin_by_interval(t, ids, 0.0).all()


def _thin_sequential(t, ids, min_interval_s):
    """The rule sighting by sighting: per landmark in time order, keep one when it is at least
    the interval after the last kept."""
    keep = np.ones(t.size, bool)
    last = {}
    for i in np.lexsort((t, ids)):
        j = int(ids[i])
        if j in last and t[i] - last[j] < min_interval_s - 1e-9:
            keep[i] = False
        else:
            last[j] = t[i]
    return keep


def test_thin_by_interval_equals_the_sequential_rule():
    """On sightings at multiples of the sensor period, with repeated times and many landmarks, on
    a small clock and on GPS seconds (~1.4e9 s, where ``t + interval`` and ``t_j - t_i`` round
    either side of the interval): the vectorised chains keep exactly what the
    sighting-by-sighting rule keeps."""
    from slamnav.mapping.select import thin_by_interval
    rng = np.random.default_rng(7)
    for period, interval, t0 in [(0.1, 1.0, 1234.5), (0.05, 0.3, 1234.5), (1 / 30, 0.7, 0.0),
                                 (0.2, 0.2, 0.0), (0.05, 0.3, 1.4e9), (0.1, 0.3, 1.4e9)]:
        n = 5000
        t = np.sort(rng.integers(0, 3000, n)) * period + t0
        ids = rng.integers(0, 150, n)
        np.testing.assert_array_equal(thin_by_interval(t, ids, interval),
                                      _thin_sequential(t, ids, interval))

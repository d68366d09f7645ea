import cv2
import numpy as np
import pytest

from ncf.geometry.camera import project
from ncf.geometry.transforms import random_rotation
from ncf.geometry.zoom import (
    distance_from_sphere,
    rotation_to_axis,
    zoom_focal,
    zoom_on,
    zoom_on_point,
)

K = np.array([[572.4, 0.0, 325.3], [0.0, 573.6, 242.0], [0.0, 0.0, 1.0]])


def test_rotation_to_axis_turns_the_direction_onto_the_optical_axis():
    rng = np.random.default_rng(0)
    for _ in range(20):
        d = np.r_[rng.uniform(-1, 1, 2), rng.uniform(0.3, 2)]
        R = rotation_to_axis(d)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R @ (d / np.linalg.norm(d)), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(rotation_to_axis([0, 0, 5.0]), np.eye(3), atol=1e-12)
    # The smallest turn: the axis of rotation is perpendicular to the optical axis (no roll).
    R = rotation_to_axis([0.3, 0.0, 1.0])
    np.testing.assert_allclose(R[1], [0, 1, 0], atol=1e-12)


def test_points_land_where_the_homography_says():
    """A point through the real camera, warped by the zoom's homography (OpenCV pixel
    convention), lands where the zoom's own projection puts it."""
    rng = np.random.default_rng(1)
    zoom = zoom_on(K, np.array([500.0, 120.0]), 600.0, 45.0, 64, 0.8, roll=0.7)
    pts = rng.normal([150.0, -120.0, 560.0], 30.0, (50, 3))
    uv_cam = project(pts, K)
    uv_zoom = project(zoom.to_zoom(pts), zoom.K)
    H = zoom.homography(K)
    opencv = cv2.perspectiveTransform((uv_cam - 0.5)[None], H)[0] + 0.5
    np.testing.assert_allclose(opencv, uv_zoom, atol=1e-6)


def test_the_zoom_looks_at_the_centre_and_frames_the_sphere():
    centre = np.array([-80.0, 40.0, 500.0])
    radius, size, fill = 41.5, 96, 0.8
    zoom = zoom_on_point(K, centre, radius, size, fill)
    np.testing.assert_allclose(zoom.to_zoom(centre), [0, 0, np.linalg.norm(centre)], atol=1e-9)
    assert zoom.distance == pytest.approx(np.linalg.norm(centre))
    # The silhouette of the sphere: a cone of half-angle asin(r / D) about the zoom axis.
    D = zoom.distance
    angle = np.arcsin(radius / D)
    for phi in np.linspace(0, 2 * np.pi, 7):
        ray = np.array([np.sin(angle) * np.cos(phi), np.sin(angle) * np.sin(phi), np.cos(angle)])
        uv = project(ray[None], zoom.K)[0]
        assert np.linalg.norm(uv - size / 2) == pytest.approx(fill * size / 2, rel=1e-9)
    f = zoom_focal(D, radius, size, fill)
    assert distance_from_sphere(fill * size / 2, radius, f) == pytest.approx(D, rel=1e-9)


def test_a_pose_maps_into_the_zoom_and_back():
    rng = np.random.default_rng(2)
    R, t = random_rotation(rng), np.array([60.0, -30.0, 700.0])
    zoom = zoom_on_point(K, t, 50.0, 64, 0.8, roll=-1.2)
    zR, zt = zoom.pose_to_zoom(R, t)
    back = zoom.pose_to_camera(zR, zt)
    np.testing.assert_allclose(back[0], R, atol=1e-12)
    np.testing.assert_allclose(back[1], t, atol=1e-9)
    model = rng.normal(0, 30, (20, 3))
    np.testing.assert_allclose(zoom.to_zoom(model @ R.T + t), model @ zR.T + zt, atol=1e-9)


def test_query_grid_covers_the_object_box():
    zoom = zoom_on_point(K, np.array([0.0, 0.0, 500.0]), 40.0, 64, 0.8)
    pts = zoom.query_grid(2.0, 5.0)
    assert pts[:, 2].min() >= 500 - 80 and pts[:, 2].max() <= 500 + 80
    uv = project(pts, zoom.K)
    assert (uv >= 0).all() and (uv < 64).all()
    # Every point of the bounding sphere is among the voxels' cells.
    sphere = np.random.default_rng(3).normal(size=(200, 3))
    sphere = sphere / np.linalg.norm(sphere, axis=1, keepdims=True) * 40 + [0, 0, 500]
    nearest = np.min(np.linalg.norm(sphere[:, None] - pts[None], axis=-1), axis=1)
    assert nearest.max() <= 5.0 * np.sqrt(3) / 2 + 1e-6


def test_silhouettes_rendered_in_the_zoom_match_the_warped_masks(toy_root):
    from ncf.bop import BopDataset
    from ncf.render.raycast import raycast

    data = BopDataset(toy_root)
    scene = data.scene("test", 1)
    im_id = scene.im_ids[0]
    K_cam = scene.camera[im_id].K
    for gt_id, gt in enumerate(scene.gt[im_id]):
        mesh = data.load_model(gt.obj_id)
        zoom = zoom_on_point(K_cam, gt.cam_t_obj, 45.0, 96, 0.8, roll=0.4)
        mask = scene.load_mask(im_id, gt_id).astype(np.uint8)
        warped = cv2.warpPerspective(mask, zoom.homography(K_cam), (96, 96),
                                     flags=cv2.INTER_NEAREST) > 0  # fmt: skip
        R, t = zoom.pose_to_zoom(gt.cam_R_obj, gt.cam_t_obj)
        silhouette = raycast([mesh], [(R, t)], zoom.K, 96, 96).depth > 0
        assert (warped & silhouette).sum() / (warped | silhouette).sum() > 0.85


def test_the_box_of_a_sphere_gives_its_distance_back():
    """For a sphere the box of its silhouette is a circle's box: with the ratio measured on
    one view, the distance of another view follows exactly from its box."""
    from ncf.methods.zoom import box_distance, sphere_box_ratio

    def box_of(centre, radius):  # the silhouette of a sphere, sampled densely on its rim
        d = np.linalg.norm(centre)
        axis = centre / d
        u = np.cross(axis, [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        angle = np.arcsin(radius / d)
        rim = [np.cos(angle) * axis + np.sin(angle) * (np.cos(p) * u + np.sin(p) * v)
               for p in np.linspace(0, 2 * np.pi, 2000)]  # fmt: skip
        uv = project(np.array(rim), K)
        lo, hi = uv.min(0), uv.max(0)
        return (lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1])

    centre = np.array([0.0, 0.0, 600.0])
    ratio = sphere_box_ratio(box_of(centre, 40.0), K, centre, 40.0)
    assert ratio == pytest.approx(1 / np.sqrt(2), rel=2e-3)  # the circle's box: r·2√2 diagonal
    other = np.array([0.0, 0.0, 350.0])
    assert box_distance(box_of(other, 40.0), K, 40.0, ratio) == pytest.approx(350.0, rel=3e-3)

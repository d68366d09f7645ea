import numpy as np
import pytest

from ncf.datasets.queries import surface_points
from ncf.geometry import project, random_rotation
from ncf.geometry.mesh import Mesh
from ncf.render.raycast import Light, ObjectRaycaster, SceneObject, raycast, render
from ncf.render.visibility import render_depth_alone
from ncf.synth.objects import builtin_objects

K = np.array([[300.0, 0.0, 80.0], [0.0, 300.0, 60.0], [0.0, 0.0, 1.0]])
W, H = 160, 120


@pytest.fixture(scope="module")
def box():
    return builtin_objects()[2].mesh


def pose(seed: int, z: float = 400.0):
    return random_rotation(np.random.default_rng(seed)), np.array([5.0, -3.0, z])


def test_depth_agrees_with_a_splatted_surface_sampling(box):
    R, t = pose(0)
    depth = raycast([box], [(R, t)], K, W, H).depth
    pts = surface_points(box.vertices, box.faces, 3_000_000, np.random.default_rng(0)) @ R.T + t
    uv = project(pts, K)
    pixel = np.floor(uv).astype(int)
    # Keep samples within 0.1 px of a pixel centre: the nearest of them is the surface that the
    # ray through the centre hits, up to the depth change over 0.1 px.
    near_centre = np.linalg.norm(uv - (pixel + 0.5), axis=1) < 0.1
    ok = (
        near_centre
        & (pixel[:, 0] >= 0)
        & (pixel[:, 0] < W)
        & (pixel[:, 1] >= 0)
        & (pixel[:, 1] < H)
    )
    zbuf = np.full((H, W), np.inf)
    np.minimum.at(zbuf, (pixel[ok, 1], pixel[ok, 0]), pts[ok, 2])
    both = (depth > 0) & np.isfinite(zbuf)
    assert both.sum() > 500
    diff = np.abs(depth[both] - zbuf[both])
    assert np.median(diff) < 0.15
    assert np.mean(diff < 1.0) > 0.97


def test_mask_agrees_with_the_projected_silhouette(box):
    import cv2

    R, t = pose(1)
    mask = raycast([box], [(R, t)], K, W, H).depth > 0
    # Rasterise the projected triangles at 8× and read the samples at the pixel centres
    # (c + 0.5, r + 0.5) → fine pixel (8c + 4, 8r + 4); cv2 fills fine pixel i at coordinate i.
    s = 8
    uv = project(box.vertices @ R.T + t, K) * s
    fine = np.zeros((H * s, W * s), np.uint8)
    for tri in np.round(uv[box.faces]).astype(np.int32):  # one by one: fillPoly is even-odd
        cv2.fillConvexPoly(fine, tri, 1)
    silhouette = fine[s // 2 :: s, s // 2 :: s] > 0
    inter = (mask & silhouette).sum()
    union = (mask | silhouette).sum()
    assert inter / union > 0.99


def test_windowed_depth_equals_the_full_image(box):
    R, t = pose(2)
    full = raycast([box], [(R, t)], K, W, H).depth
    np.testing.assert_array_equal(render_depth_alone(box, (R, t), K, W, H), full)
    R, t = pose(3, z=150.0)  # partly outside the image
    t = t + np.array([60.0, 0.0, 0.0])
    full = raycast([box], [(R, t)], K, W, H).depth
    np.testing.assert_array_equal(render_depth_alone(box, (R, t), K, W, H), full)


def test_casting_in_the_object_frame_equals_casting_the_posed_mesh(box):
    caster = ObjectRaycaster(box)
    for seed in range(3):
        R, t = pose(seed, z=300.0 + 100.0 * seed)
        posed, turned = raycast([box], [(R, t)], K, W, H), caster.cast(R, t, K, W, H)
        hit = posed.instance >= 0
        assert hit.mean() > 0.05
        assert ((turned.instance >= 0) != hit).mean() < 1e-3  # float32 rays: edge pixels only
        both = hit & (turned.instance >= 0)
        np.testing.assert_allclose(turned.depth[both], posed.depth[both], atol=1e-2)
        np.testing.assert_allclose(turned.normals[both], posed.normals[both], atol=1e-4)
        assert (turned.depth[~(turned.instance >= 0)] == 0).all()


def test_instance_ids_follow_depth_order(box):
    near = (np.eye(3), np.array([0.0, 0.0, 300.0]))
    far = (np.eye(3), np.array([0.0, 0.0, 600.0]))
    cast = raycast([box, box], [far, near], K, W, H)
    assert cast.instance[H // 2, W // 2] == 1
    assert cast.depth[H // 2, W // 2] == pytest.approx(300.0 - 15.0, abs=1e-3)


def quad(size: float = 100.0, **kwargs) -> Mesh:
    h = size / 2
    return Mesh(
        vertices=np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]]),
        faces=np.array([[0, 1, 2], [0, 2, 3]]),
        **kwargs,
    )


def test_uv_texture_is_sampled_with_v_up():
    texture = np.zeros((2, 2, 3), np.uint8)
    texture[0] = [255, 0, 0]  # top row (v = 1): red
    texture[1] = [0, 0, 255]  # bottom row (v = 0): blue
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    obj = SceneObject(quad(texture_uv=uv), np.eye(3), np.array([0.0, 0.0, 500.0]), texture, 0.0)
    light = Light(direction=np.array([0.0, 0.0, 1.0]))
    rgb = render([obj], K, W, H, [light], ambient=0.0).rgb
    # Object y points down in the image: y = −50 (v = 0, blue) is at the top.
    top, bottom = rgb[H // 2 - 20, W // 2], rgb[H // 2 + 20, W // 2]
    assert top[2] > 200 and top[0] < 60
    assert bottom[0] > 200 and bottom[2] < 60


def test_cast_shadows_darken_the_plane():
    white = np.full((4, 3), 200, np.uint8)
    plane = SceneObject(
        quad(1000.0, colors=white), np.eye(3), np.array([0.0, 0.0, 800.0]), None, 0.0
    )
    blocker = SceneObject(
        quad(60.0, colors=white), np.eye(3), np.array([0.0, 0.0, 700.0]), None, 0.0
    )
    # Light above the camera: the shadow of the blocker (v ≈ 47–73) falls at v ≈ 69–96.
    light = Light(position=np.array([0.0, -300.0, 200.0]))
    lit = render([plane], K, W, H, [light], ambient=0.1).rgb.astype(int)
    shadowed = render([plane, blocker], K, W, H, [light], ambient=0.1).rgb.astype(int)
    assert shadowed[88, W // 2].mean() < 0.6 * lit[88, W // 2].mean()
    np.testing.assert_array_equal(shadowed[110, 5], lit[110, 5])  # far from the shadow


def test_supersampling_antialiases_edges():
    tilted = random_rotation(np.random.default_rng(5))
    obj = SceneObject(quad(40.0), tilted, np.array([0.0, 0.0, 500.0]))
    light = [Light(direction=np.array([0.0, 0.0, 1.0]))]
    back = np.zeros((H, W, 3), np.uint8)
    hard = render([obj], K, W, H, light, ambient=0.0, background=back).rgb[..., 0]
    soft = render([obj], K, W, H, light, ambient=0.0, background=back, supersample=4).rgb[..., 0]
    assert len(np.unique(soft)) > len(np.unique(hard)) + 2  # intermediate edge values appear
    assert abs(int(soft.astype(int).sum()) - int(hard.astype(int).sum())) < 0.05 * hard.sum()


def test_light_needs_one_kind():
    with pytest.raises(ValueError):
        Light()


def test_analytic_floor_matches_the_floor_as_a_mesh(box):
    from ncf.render.raycast import floor_square
    from ncf.synth.textures import procedural

    rng = np.random.default_rng(0)
    square = floor_square(2000.0)
    tilt = np.array([[1.0, 0, 0], [0, np.cos(2.2), -np.sin(2.2)], [0, np.sin(2.2), np.cos(2.2)]])
    floor = SceneObject(
        Mesh(square.vertices, square.faces, texture_uv=square.texture_uv * 8.0),
        tilt,  # normal (0, −0.81, −0.59): facing the camera, seen from above
        np.array([0.0, 40.0, 520.0]),
        procedural(rng, 64, 64, "checkers"),
        specular=0.3,
        shininess=12.0,
    )
    obj = SceneObject(box, *pose(4, z=450.0))
    lights = [Light(position=np.array([100.0, -400.0, 100.0]), intensity=0.7),
              Light(direction=np.array([0.3, 0.5, 1.0]), intensity=0.4)]  # fmt: skip
    analytic = render([obj], K, W, H, lights, floor=floor)
    meshed = render([obj, floor], K, W, H, lights)
    np.testing.assert_array_equal(analytic.instance, meshed.instance)
    np.testing.assert_allclose(analytic.depth, meshed.depth, rtol=1e-4)
    diff = np.abs(analytic.rgb.astype(int) - meshed.rgb.astype(int))
    assert np.median(diff) <= 1 and np.mean(diff > 8) < 0.01

"""The tabletop composition: camera geometry, objects at rest without overlap, a complete BOP
split, and the annotation statistics that set it (recovered exactly on known scenes)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ncf import bop
from ncf.bop.check import check_dataset
from ncf.geometry.polygon import convex_hull_2d, overlap
from ncf.geometry.transforms import axis_angle_to_matrix
from ncf.synth.config import SynthConfig
from ncf.synth.job import SynthJob
from ncf.synth.objects import builtin_objects
from ncf.synth.scene import distractor_pool
from ncf.synth.statistics import scene_statistics, tabletop_options
from ncf.synth.tabletop import TabletopConfig, compose_view, kelvin_to_rgb, table_camera
from ncf.synth.writer import synthesize
from ncf.training.data_recipe import synth_job

LMO = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "lmo"
SMALL = SynthConfig(width=160, height=120)
TABLETOP = TabletopConfig(distance_mm=(500.0, 700.0), targets=(2, 4), clutter=(3, 6))


def _models():
    objects = builtin_objects()
    return {
        i: (o.mesh, float(np.linalg.norm(o.mesh.vertices, axis=1).max()), None)
        for i, o in objects.items()
    }


def test_the_camera_looks_at_its_aim_from_the_configured_distance_elevation_and_roll():
    config = TabletopConfig(distance_mm=(800.0, 900.0), elevation_deg=(20.0, 30.0), roll_deg=10.0)
    rng = np.random.default_rng(0)
    K = SMALL.K
    for _ in range(50):
        camera = table_camera(rng, config, K, 640, 480)
        R, t = camera.cam_R_table, camera.cam_t_table
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1)
        assert np.allclose(R @ camera.eye + t, 0.0, atol=1e-9)
        aim = R @ camera.aim + t  # on the optical axis, in front
        assert abs(aim[0]) < 1e-9 and abs(aim[1]) < 1e-9 and 800.0 <= aim[2] <= 900.0
        offset = camera.eye - camera.aim
        elevation = math.degrees(math.asin(offset[2] / np.linalg.norm(offset)))
        assert 20.0 - 1e-9 <= elevation <= 30.0 + 1e-9
        up = R @ np.array([0.0, 0.0, 1.0])  # the table normal seen in the image
        assert abs(math.degrees(math.atan2(up[0], -up[1]))) <= 10.0 + 1e-9
        assert np.linalg.norm(camera.aim[:2]) <= 0.25 * camera.radius + 1e-9
        # The cluster's disc is framed: its rim projects into the image.
        rim = [
            camera.radius * np.array([math.cos(a), math.sin(a), 0.0])
            for a in np.linspace(0, 6.28, 64)
        ]
        uv = np.array([K @ (R @ p + t) for p in rim])
        uv = uv[:, :2] / uv[:, 2:]
        assert (uv >= -1e-6).all() and (uv[:, 0] <= 640 + 1e-6).all()
        assert (uv[:, 1] <= 480 + 1e-6).all()


@pytest.fixture(scope="module")
def views():
    models, pool = _models(), distractor_pool(np.random.default_rng(1), 6)
    return [
        compose_view(np.random.default_rng(seed), SMALL, TABLETOP, models, list(models), pool, None)
        for seed in range(4)
    ]


def test_every_object_rests_on_the_table_and_no_two_footprints_overlap(views):
    for view in views:
        n = view.table.normal
        assert -view.table.point @ n > 0  # the camera is above the table
        # The table frame: z along the normal; footprints are the objects seen from above.
        x = np.cross(n, [1.0, 0.0, 0.0])
        x /= np.linalg.norm(x)
        frame = np.stack([x, np.cross(n, x), n])
        feet = []
        for placed in view.annotated:
            obj = placed.scene_object
            posed = (obj.posed_vertices() - view.table.point) @ frame.T
            assert posed[:, 2].min() == pytest.approx(0.0, abs=1e-6)  # resting, not sunk
            feet.append(convex_hull_2d(posed[:, :2]))
        for i in range(len(feet)):
            for j in range(i):
                assert not overlap(feet[i], feet[j], clearance=0.4)
        assert 2 <= len(view.annotated) <= 4
        assert len({p.obj_id for p in view.annotated}) == len(view.annotated)


def test_a_view_is_reproducible_from_its_seed_and_shows_its_objects(views):
    models, pool = _models(), distractor_pool(np.random.default_rng(1), 6)
    again = compose_view(
        np.random.default_rng(0), SMALL, TABLETOP, models, list(models), pool, None
    )
    assert np.array_equal(again.rgb, views[0].rgb) and np.array_equal(again.depth, views[0].depth)
    # A large distractor set down before the targets can hide them all; most views show some.
    showing = [
        any(i < len(view.annotated) for i in set(np.unique(view.instance)) - {-1}) for view in views
    ]
    assert sum(showing) >= len(views) - 1


def test_light_colours_follow_the_black_body_from_warm_to_cool():
    warm, daylight, cool = kelvin_to_rgb(2700), kelvin_to_rgb(6600), kelvin_to_rgb(10000)
    assert warm[0] == 1.0 and warm[2] < 0.3  # red-orange
    assert np.allclose(daylight, 1.0, atol=0.02)  # near white
    assert cool[2] == 1.0 and cool[0] < 0.8  # blue


def test_a_tabletop_split_is_a_complete_bop_split_recorded_for_regeneration(tmp_path):
    out = tmp_path / "ds"
    job = SynthJob(out=out, split="train_synth", num_images=3, config=SMALL, seed=2,
                   composition="tabletop", tabletop=TABLETOP)  # fmt: skip
    synthesize(job, None)
    report = check_dataset(out)
    assert report.ok, report.problems
    settings = json.loads((out / "synth_config.json").read_text())["train_synth"]
    assert settings["composition"] == "tabletop"
    assert settings["tabletop"]["distance_mm"] == [500.0, 700.0]
    again = synth_job(out, settings)  # what a snapshot's recipe renders
    assert again.tabletop == TABLETOP and again.composition == "tabletop"
    assert again.settings() == job.settings()
    assert synthesize(job, None)["images"] == 0  # resumed: nothing to redo
    # A scatter split records the settings of earlier versions, so their data stays valid.
    assert "composition" not in SynthJob(out=out, split="s", num_images=1).settings()


def _write_split(root: Path, poses: dict[int, list[tuple[np.ndarray, np.ndarray]]]) -> None:
    scene = root / "test" / "000001"
    K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    bop.save_scene_camera(scene / "scene_camera.json", {i: bop.CameraInfo(K, 1.0) for i in poses})
    bop.save_scene_gt(
        scene / "scene_gt.json",
        {i: [bop.GroundTruth(k + 1, R, t) for k, (R, t) in enumerate(p)] for i, p in poses.items()},
    )


def test_scene_statistics_recover_the_camera_of_known_tabletop_scenes(tmp_path):
    rng = np.random.default_rng(5)
    truth, poses = [], {}
    for im_id in range(6):
        config = TabletopConfig(elevation_deg=(10.0, 80.0), roll_deg=40.0)
        camera = table_camera(rng, config, SMALL.K, 640, 480)
        R, t = camera.cam_R_table, camera.cam_t_table
        spots = [np.array([x, y, 0.0]) for x, y in rng.uniform(-150, 150, (3, 2))]
        yaws = [axis_angle_to_matrix([0.0, 0, 1], a) for a in rng.uniform(0, 6.28, 3)]
        poses[im_id] = [(R @ Y, R @ p + t) for Y, p in zip(yaws, spots, strict=True)]
        centroid = np.mean(spots, axis=0)
        offset = camera.eye - centroid
        up = R @ np.array([0.0, 0, 1])
        truth.append(
            (math.degrees(math.asin(offset[2] / np.linalg.norm(offset))),
             math.degrees(math.atan2(up[0], -up[1])), np.linalg.norm(offset))
        )  # fmt: skip
    _write_split(tmp_path, poses)
    stats = scene_statistics(str(tmp_path), "test")
    assert stats.elevation_deg == pytest.approx([e for e, _, _ in truth], abs=1e-9)
    assert stats.roll_deg == pytest.approx([r for _, r, _ in truth], abs=1e-9)
    assert stats.centroid_distance_mm == pytest.approx([d for _, _, d in truth], rel=1e-12)
    assert stats.upright_share == 1.0 and list(stats.instances) == [3] * 6
    options = tabletop_options(stats, low=0.0, high=1.0)
    low, high = (
        float(v) for v in options[options.index("--tabletop-elevation-deg") + 1].split(",")
    )
    assert low == round(min(e for e, _, _ in truth)) and high == round(max(e for e, _, _ in truth))


@pytest.mark.skipif(not (LMO / "test").is_dir(), reason="the real LM-O data is not here")
def test_the_real_lmo_scenes_stand_upright_and_are_seen_from_above_at_arms_length():
    stats = scene_statistics(str(LMO), "test", {1, 5, 6, 8, 9, 10, 11, 12})
    assert stats.upright_share > 0.85  # the z-up assumption holds for LM-O
    assert 25.0 < np.median(stats.elevation_deg) < 50.0
    assert 850.0 < np.median(stats.centroid_distance_mm) < 1100.0


def test_occluders_set_down_before_the_targets_hide_more_of_them():
    models, pool = _models(), distractor_pool(np.random.default_rng(1), 6)
    shown = {}
    for share in (0.0, 1.0):
        config = TabletopConfig(distance_mm=(500.0, 600.0), targets=(2, 2), clutter=(4, 4),
                                occluder_share=share, touching_share=0.0)  # fmt: skip
        pixels = 0
        for seed in range(8):
            view = compose_view(
                np.random.default_rng(seed), SMALL, config, {1: models[1], 2: models[2]}, [1, 2],
                pool, None,
            )  # fmt: skip
            pixels += int(np.isin(view.instance, [0, 1]).sum())  # the two targets
        shown[share] = pixels
    assert shown[1.0] < 0.85 * shown[0.0]


def test_objects_in_random_orientations_give_no_camera_measures(tmp_path):
    from ncf.geometry.transforms import random_rotation

    rng = np.random.default_rng(2)
    poses = {
        i: [(random_rotation(rng), np.array([0.0, 0.0, 800.0]) + rng.normal(0, 50, 3))
            for _ in range(4)]
        for i in range(5)
    }  # fmt: skip
    _write_split(tmp_path, poses)
    stats = scene_statistics(str(tmp_path), "test")
    assert stats.upright_share < 0.5 and len(stats.elevation_deg) == 0
    assert len(stats.distance_mm) == 20  # the per-instance measures are still there

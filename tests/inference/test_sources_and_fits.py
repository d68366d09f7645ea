import numpy as np

from ncf.bop import BopDataset
from ncf.bop.detections import Detection, save_detections
from ncf.inference.detections import FileDetections, GtDetections
from ncf.inference.estimate import Correspondences, EstimateRequest, sequential_fits
from ncf.methods.zoom import through_zooms


def test_gt_boxes_come_most_visible_first_and_a_file_reports_its_time(toy_root, tmp_path):
    data = BopDataset(toy_root)
    boxes, seconds = GtDetections(data, "test").detect(1, 0, None, None)
    infos = data.scene("test", 1).gt_info[0]
    assert seconds == 0.0 and len(boxes) == len(infos)
    fracts = sorted((i.visib_fract for i in infos), reverse=True)
    assert [tuple(map(float, i.bbox_obj)) for i in sorted(infos, key=lambda i: -i.visib_fract)] \
        == [b.bbox for b in boxes] and fracts[0] >= fracts[-1]  # fmt: skip
    save_detections(tmp_path / "d.json", [Detection(1, 0, 1, (1, 2, 3, 4), 0.5, 0.25),
                                          Detection(1, 0, 2, (1, 2, 3, 4), 0.9, 0.25)])  # fmt: skip
    found, elsewhere = FileDetections(tmp_path / "d.json").detect(1, 0, None, None)
    assert [d.obj_id for d in found] == [2, 1] and elsewhere == 0.25
    assert FileDetections(tmp_path / "d.json").detect(1, 7, None, None) == ([], 0.0)


def test_sequential_fits_explain_two_instances_and_report_the_rest():
    rng = np.random.default_rng(0)
    y = rng.normal(0, 20, (40, 3))
    x = np.concatenate([y[:20] + np.array([0, 0, 500.0]), y[20:] + np.array([100, 0, 600.0])])
    found = Correspondences(x, y, np.zeros(40), np.zeros(40, bool))

    def solve(which, attempt):  # "RANSAC" that takes the first instance left
        first = which[0] < 20
        inliers = (which < 20) if first else (which >= 20)
        t = np.array([0, 0, 500.0]) if first else np.array([100, 0, 600.0])
        return True, np.eye(3), t, inliers

    fits = sequential_fits(found, solve, 3, 3, 40, 3, keep=True)
    assert [f.num_inliers for f in fits] == [20, 20]
    inliers = fits[0].correspondences.inliers
    assert inliers[:20].all() and not inliers[20:].any()
    (none,) = sequential_fits(Correspondences(x[:2], y[:2], np.zeros(2), np.zeros(2, bool)),
                              solve, 3, 3, 2, 1, keep=False)  # fmt: skip
    assert not none.has_pose and none.reason == "too few correspondences left"


def test_through_zooms_refines_on_the_pose_found_and_keeps_a_failed_refinement_out():
    class Planner:
        def zoom(self, K, box):
            return ("box", box.obj_id)

        def zoom_on_pose(self, K, obj_id, R, t):
            return ("pose", tuple(t))

    from ncf.inference.estimate import PoseEstimate, no_pose

    seen = []

    def look(zoom, timings):
        seen.append(zoom)
        if zoom[0] == "box":
            return PoseEstimate(np.eye(3), np.array([0, 0, 500.0]), 10.0, 20, 10, 100)
        return no_pose("nothing")  # the second look fails: the first estimate stays

    boxes = (Detection(0, 0, 1, (0, 0, 10, 10)), Detection(0, 0, 1, (5, 5, 10, 10)))
    out = through_zooms(Planner(), np.eye(3), 1, EstimateRequest(boxes=boxes, max_instances=1),
                        refine=1, look=look)  # fmt: skip
    assert len(out) == 1 and out[0].has_pose and out[0].cam_t_obj[2] == 500
    assert seen == [("box", 1), ("pose", (0.0, 0.0, 500.0))]
    assert set(out[0].timings) == {"features", "field", "ransac", "total"}
    (none,) = through_zooms(Planner(), np.eye(3), 1, EstimateRequest(), 1, look)
    assert none.reason == "no detection of the object"

import json

import pytest

from ncf.bop.detections import Detection, by_image, load_detections, save_detections
from ncf.errors import DataError

GOOD = {"scene_id": 1, "image_id": 0, "category_id": 2, "bbox": [10.5, 20.0, 30.0, 40.0],
        "score": 0.9, "time": 0.05, "segmentation": {"counts": "x", "size": [1, 1]}}  # fmt: skip


def test_round_trip_and_grouping(tmp_path):
    found = [Detection(1, 0, 2, (10.5, 20.0, 30.0, 40.0), 0.9, 0.05),
             Detection(1, 0, 1, (0.0, 0.0, 5.0, 5.0), 0.95, 0.05),
             Detection(2, 3, 1, (1.0, 2.0, 3.0, 4.0), 0.5, 0.01)]  # fmt: skip
    save_detections(tmp_path / "d.json", found)
    again = load_detections(tmp_path / "d.json")
    assert again == found
    grouped = by_image(again)
    assert [d.obj_id for d in grouped[(1, 0)]] == [1, 2]  # best score first
    assert Detection(1, 0, 1, (0.0, 0.0, 4.0, 6.0)).centre == (2.0, 3.0)


def test_bop_default_detections_with_extra_keys_are_read(tmp_path):
    path = tmp_path / "cnos.json"
    path.write_text(json.dumps([GOOD, {**GOOD, "score": 0.1}]))
    (a, b) = load_detections(path, image_sizes={(1, 0): (640, 480)}, obj_ids={1, 2})
    assert a.bbox == (10.5, 20.0, 30.0, 40.0) and a.time == 0.05 and b.score == 0.1


@pytest.mark.parametrize(
    ("content", "field", "why"),
    [
        ({"a": 1}, None, "expected a JSON list"),
        ([3], "[0]", "expected an object"),
        ([{**GOOD, "bbox": [1, 2, 3]}], "[0].bbox", "expected [x, y, w, h]"),
        ([{**GOOD, "bbox": [1, 2, 0, 4]}], "[0].bbox", "zero or negative size"),
        ([{**GOOD, "bbox": [700, 2, 5, 4]}], "[0].bbox", "outside the 640×480 image"),
        ([{**GOOD, "category_id": 7}], "[0].category_id", "unknown obj_id 7"),
        ([GOOD, {**GOOD, "score": float("nan")}], "[1].score", "not finite"),
        ([{**GOOD, "image_id": "0"}], "[0].image_id", "non-negative integer"),
        ([{k: v for k, v in GOOD.items() if k != "scene_id"}], "[0].scene_id", "integer"),
        ([{**GOOD, "bbox": [1, 2, "w", 4]}], "[0].bbox", "expected a number"),
    ],
)
def test_bad_detections_are_one_line_naming_the_entry(tmp_path, content, field, why):
    path = tmp_path / "d.json"
    path.write_text(json.dumps(content, allow_nan=True))
    with pytest.raises(DataError) as error:
        load_detections(path, image_sizes={(1, 0): (640, 480)}, obj_ids={1, 2})
    assert error.value.field == field and why in error.value.reason
    assert str(error.value).count("\n") == 0


def test_a_file_that_is_not_json_names_the_file(tmp_path):
    path = tmp_path / "d.json"
    path.write_text("[{")
    with pytest.raises(DataError, match="malformed JSON"):
        load_detections(path)

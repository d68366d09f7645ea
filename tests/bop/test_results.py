import numpy as np
import pytest

from ncf.bop.results import HEADER, Estimate, format_results, read_results, write_results
from ncf.errors import DataError
from ncf.geometry import random_rotation


def estimates():
    rng = np.random.default_rng(0)
    return [
        Estimate(
            2, 3, obj, float(rng.random()), random_rotation(rng), rng.normal(size=3) * 300, 0.25
        )
        for obj in (1, 5)
    ] + [Estimate(2, 4, 1, 0.5, np.eye(3), np.array([1.0, 2.0, 3.0]), -1.0)]


def test_round_trip_is_exact(tmp_path):
    path = tmp_path / "ncf_lmo-test.csv"
    write_results(path, estimates())
    text = path.read_text()
    assert text.startswith(HEADER + "\n") and not text.endswith("\n")
    back = read_results(path)
    for a, b in zip(estimates(), back, strict=True):
        assert (a.scene_id, a.im_id, a.obj_id, a.score, a.time) == (
            b.scene_id,
            b.im_id,
            b.obj_id,
            b.score,
            b.time,
        )
        np.testing.assert_array_equal(a.cam_R_obj, b.cam_R_obj)  # str() of a float round-trips
        np.testing.assert_array_equal(a.cam_t_obj, b.cam_t_obj)


def test_line_format_matches_bop_toolkit():
    line = format_results([Estimate(1, 2, 3, 0.5, np.eye(3), np.array([1.0, 2.5, 3.0]), 0.1)])
    assert line.split("\n")[1] == "1,2,3,0.5,1.0 0.0 0.0 0.0 1.0 0.0 0.0 0.0 1.0,1.0 2.5 3.0,0.1"


def test_reads_the_bop_eval_check_results(tmp_path):
    from tests.conftest import BOP_EVAL_CHECK

    path = BOP_EVAL_CHECK / "harnesscheck_lmo-test.csv"
    if not path.is_file():
        pytest.skip("bop_eval_check data not found")
    rows = read_results(path)
    assert len(rows) == 5 and all(r.scene_id == 2 for r in rows)


@pytest.mark.parametrize(
    ("line", "field"),
    [
        ("1,2,3,0.5,1 0 0 0 1 0 0 0 1,1 2 3", "line 3"),
        ("1,2,x,0.5,1 0 0 0 1 0 0 0 1,1 2 3,0.1", "line 3.obj_id"),
        ("1,2,3,0.5,1 0 0 0 1 0 0 0,1 2 3,0.1", "line 3.R"),
        ("1,2,3,0.5,1 0 0 0 1 0 0 0 1,1 2,0.1", "line 3.t"),
        ("1,2,3,0.5,1 0 0 0 1 0 0 0 1,1 2 3,oops", "line 3.time"),
        ("1,1,3,0.5,1 0 0 0 1 0 0 0 1,1 2 3,0.7", "line 3.time"),  # image (1, 1) said 0.1
    ],
)
def test_a_bad_line_is_reported_by_number(tmp_path, line, field):
    path = tmp_path / "r.csv"
    path.write_text(f"{HEADER}\n1,1,1,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n{line}\n")
    with pytest.raises(DataError) as err:
        read_results(path)
    assert err.value.field == field and err.value.path == path


def test_header_only_on_the_first_line_and_blank_lines_ignored(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("1,1,1,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n\n")
    assert len(read_results(path)) == 1
    path.write_text(f"1,1,1,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n{HEADER}\n")
    with pytest.raises(DataError, match="line 2"):
        read_results(path)


def test_writer_refuses_two_times_for_one_image():
    rows = estimates()[:2]
    rows[1] = Estimate(2, 3, 5, 0.1, np.eye(3), np.zeros(3), 0.9)
    with pytest.raises(ValueError, match="one time per image"):
        format_results(rows)

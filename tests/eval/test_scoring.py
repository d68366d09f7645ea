import numpy as np
import pytest

from ncf.bop import GroundTruth, GroundTruthInfo, Target
from ncf.eval.pose_errors import EstimateErrors
from ncf.eval.scoring import match, score, valid_gts


def info(fract):
    return GroundTruthInfo(None, None, 100, 100, int(100 * fract), fract)


def test_valid_gts_are_the_inst_count_most_visible():
    gts = {
        (1, 0): [GroundTruth(3, np.eye(3), np.zeros(3)) for _ in range(3)]
        + [GroundTruth(4, np.eye(3), np.zeros(3))]
    }
    infos = {(1, 0): [info(0.3), info(0.9), info(0.9), info(0.05)]}
    valid = valid_gts([Target(1, 0, 3, 2)], gts, infos)
    assert [g.gt_id for g in valid] == [1, 2]  # ties by gt_id; object 4 has no target


def record(score, errors, est_id=0, obj_id=3):
    values = {"mssd": {g: [e] for g, e in errors.items()}}
    return EstimateErrors(1, 0, obj_id, est_id, score, values, {g: 1.0 for g in errors})


def mssd(r, g):
    return r.errors["mssd"][g][0]


def test_two_instances_higher_score_matches_first():
    valid = {(1, 0, 0), (1, 0, 1)}
    a = record(0.9, {0: 5.0, 1: 3.0})
    b = record(0.8, {0: 4.0, 1: 2.0}, est_id=1)
    # a (higher score) takes gt 1 (its lowest error); b gets gt 0 although gt 1 suits it better.
    assert match([b, a], valid, mssd, 10.0) == {(1, 0, 0), (1, 0, 1)}
    assert match([a], valid, mssd, 4.0) == {(1, 0, 1)}
    assert match([a, b], valid, mssd, 3.0) == {(1, 0, 1)}  # strict <: a's 3.0 fails, b's 2.0 wins


def test_ties_in_score_keep_file_order_and_ties_in_error_take_the_first_key():
    valid = {(1, 0, 2), (1, 0, 10)}
    first = record(0.5, {2: 1.0, 10: 1.0})
    second = record(0.5, {2: 0.5, 10: 9.0}, est_id=1)
    # Equal errors: the toolkit reads gt_ids as sorted strings, "10" before "2".
    assert match([first], valid, mssd, 5.0) == {(1, 0, 10)}
    # Equal scores: file order; first takes "10", second then takes 2.
    assert match([first, second], valid, mssd, 5.0) == {(1, 0, 2), (1, 0, 10)}
    # The other order: second takes 2 first, first then takes 10.
    assert match([second, first], valid, mssd, 5.0) == {(1, 0, 2), (1, 0, 10)}


def test_recall_is_pooled_and_invalid_gts_never_count():
    gts = {(1, 0): [GroundTruth(3, np.eye(3), np.zeros(3))] * 2}
    infos = {(1, 0): [info(0.8), info(0.02)]}
    instances = valid_gts([Target(1, 0, 3, 1)], gts, infos)
    perfect_on_invalid = record(0.9, {0: 1000.0, 1: 0.0})
    s = score([perfect_on_invalid], instances, ["mssd"], {3: 100.0}, 640)
    assert s.recall("mssd") == 0.0
    good = record(0.9, {0: 7.0, 1: 0.0})  # 7 / 100 = 0.07: below 9 of the 10 thresholds
    assert score([good], instances, ["mssd"], {3: 100.0}, 640).recall("mssd") == pytest.approx(0.9)


def test_recall_at_one_threshold_counts_the_instances_below_it():
    gts = {(1, 0): [GroundTruth(3, np.eye(3), np.zeros(3))] * 4}
    infos = {(1, 0): [info(0.9)] * 4}
    instances = valid_gts([Target(1, 0, 3, 4)], gts, infos)
    # e / d = 0.04, 0.07, 0.12, none: below 0.05 one of four, below 0.10 two, below 0.15 three.
    estimates = [record(0.9 - 0.1 * g, {g: e}, est_id=g) for g, e in enumerate((4.0, 7.0, 12.0))]
    s = score(estimates, instances, ["mssd"], {3: 100.0}, 640)
    assert [s.recall_at("mssd", k) for k in range(4)] == [0.25, 0.5, 0.75, 0.75]
    assert s.recall("mssd") == pytest.approx((0.25 + 0.5 + 8 * 0.75) / 10)
    assert s.recall_at("mssd", 1, where=lambda g: g.gt_id >= 2) == 0.0

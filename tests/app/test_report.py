"""The demo report's tables, from hand-made evaluations."""

from ncf.app.report import object_table, ratio
from ncf.eval.evaluate import Evaluation


def evaluation(ar: float, per_object: dict[int, float]) -> Evaluation:
    return Evaluation(scores={"bop19_average_recall": ar},
                      per_object=[{"obj_id": str(k), "ar": v} for k, v in per_object.items()],
                      per_visibility=[], records=[], error_types=[], vsd_delta=15.0)  # fmt: skip


def test_ratio_of_two_ars():
    assert ratio(0.625, 0.428) == "1.46×"
    assert ratio(0.5, 0.5) == "1.00×"
    assert ratio(None, 0.4) == "–"  # no model for the object
    assert ratio(0.3, None) == "–"
    assert ratio(0.3, 0.0) == "–"  # BL-full found no pose: no finite ratio
    assert ratio(float("nan"), 0.4) == "–"


def test_the_object_table_gives_ncf_over_bl_full_per_object_and_overall():
    evaluations = {
        "NCF": evaluation(0.56, {1: 0.625, 2: 0.570}),
        "BL-full": evaluation(0.49, {1: 0.428}),  # no model of object 2
        "BL-visib": evaluation(0.51, {1: 0.473}),
    }
    page = object_table(evaluations, {1: "pebble", 2: "box"})
    assert "<th>NCF ÷ BL-full</th>" in page
    rows = page.split("</tr>")
    pebble = next(r for r in rows if "1 (pebble)" in r)
    assert pebble.endswith("<td>0.625</td><td>0.428</td><td>0.473</td><td>1.46×</td>"), pebble
    box = next(r for r in rows if "2 (box)" in r)
    assert box.endswith("<td>0.570</td><td>–</td><td>–</td><td>–</td>"), box
    total = next(r for r in rows if "<td>AR</td>" in r)
    assert total.endswith("<td>1.14×</td>"), total  # 0.56 / 0.49


def test_the_object_table_has_no_ratio_without_both_methods():
    page = object_table({"NCF": evaluation(0.5, {1: 0.5}), "BL-visib": evaluation(0.4, {1: 0.4})},
                        {1: "pebble"})  # fmt: skip
    assert "÷" not in page and "×" not in page


def test_a_methods_name_has_one_file_name_everywhere():
    from ncf.app.report import slug

    assert slug("NCF, GT boxes") == "ncf-gt-boxes"
    assert [slug(n) for n in ("NCF", "BL-full", "BL-visib")] == ["ncf", "bl-full", "bl-visib"]

"""BOP'19 results CSV: ``scene_id,im_id,obj_id,score,R,t,time`` (docs/evaluation.md §2).

R is 9 space-separated floats, row-major cam_R_obj; t is 3 floats in mm; time is the wall time
in seconds for the whole image, the same on every row of that image (−1 = unknown).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ncf.bop.files import write_text
from ncf.errors import DataError

HEADER = "scene_id,im_id,obj_id,score,R,t,time"
#: bop_toolkit's check_consistent_timings tolerance between rows of one image, seconds.
TIME_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Estimate:
    """One row: a pose estimate of ``obj_id`` in image (scene_id, im_id).

    Attributes:
        cam_R_obj: (3, 3) float64 rotation.
        cam_t_obj: (3,) float64 translation, mm.
        score: confidence, higher is better.
        time: seconds for the whole image, −1 when unknown.
    """

    scene_id: int
    im_id: int
    obj_id: int
    score: float
    cam_R_obj: np.ndarray
    cam_t_obj: np.ndarray
    time: float = -1.0
    line: int = 0
    """Line number in the file it was read from (0 when not read from a file)."""


def read_results(path: str | Path) -> list[Estimate]:
    """Reads a results CSV exactly as bop_toolkit's ``load_bop_results`` (bop19) does.

    The header is skipped only on the first line. Blank lines are ignored. Every other line must
    split into 7 fields; estimates of one image must share one time (within 1 ms).

    Raises:
        DataError: naming the file and the line number of the first bad line.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").split("\n")
    except FileNotFoundError:
        raise DataError(path, None, "results file not found") from None
    out: list[Estimate] = []
    times: dict[tuple[int, int], tuple[float, int]] = {}
    for number, line in enumerate(lines, start=1):
        if (number == 1 and HEADER in line) or not line.strip():
            continue
        est = _parse_line(path, number, line)
        first = times.setdefault((est.scene_id, est.im_id), (est.time, number))
        if abs(first[0] - est.time) > TIME_TOLERANCE:
            raise DataError(
                path,
                f"line {number}.time",
                f"{est.time} differs from {first[0]} on line {first[1]} for the same image "
                f"(scene {est.scene_id}, image {est.im_id})",
            )
        out.append(est)
    return out


def _parse_line(path: Path, number: int, line: str) -> Estimate:
    fields = line.rstrip("\r").split(",")
    if len(fields) != 7:
        raise DataError(
            path, f"line {number}", f"expected 7 comma-separated fields, got {len(fields)}"
        )
    names = ("scene_id", "im_id", "obj_id", "score", "R", "t", "time")
    parsed = []
    for name, text in zip(names, fields, strict=True):
        try:
            if name in ("scene_id", "im_id", "obj_id"):
                parsed.append(int(text))
            elif name in ("R", "t"):
                values = np.array([float(v) for v in text.split()], np.float64)
                want = 9 if name == "R" else 3
                if values.size != want:
                    raise ValueError(f"expected {want} space-separated numbers, got {values.size}")
                parsed.append(values.reshape(3, 3) if name == "R" else values)
            else:
                parsed.append(float(text))
        except ValueError as err:
            reason = str(err) if "expected" in str(err) else f"not a number: {text.strip()!r:.40}"
            raise DataError(path, f"line {number}.{name}", reason) from None
    return Estimate(*parsed, line=number)


def format_results(estimates: Iterable[Estimate]) -> str:
    """The CSV text, written as bop_toolkit's ``save_bop_results`` writes it.

    Values are ``str()`` of Python floats; lines are joined by ``\\n`` with no trailing newline.

    Raises:
        ValueError: two estimates of one image carry different times.
    """
    lines = [HEADER]
    times: dict[tuple[int, int], float] = {}
    for e in estimates:
        first = times.setdefault((e.scene_id, e.im_id), float(e.time))
        if abs(first - float(e.time)) > TIME_TOLERANCE:
            raise ValueError(
                f"scene {e.scene_id} image {e.im_id}: times {first} and {e.time} differ; "
                "BOP needs one time per image"
            )
        R = " ".join(str(v) for v in np.asarray(e.cam_R_obj, np.float64).reshape(9).tolist())
        t = " ".join(str(v) for v in np.asarray(e.cam_t_obj, np.float64).reshape(3).tolist())
        lines.append(
            f"{int(e.scene_id)},{int(e.im_id)},{int(e.obj_id)},{float(e.score)},{R},{t},"
            f"{float(e.time)}"
        )
    return "\n".join(lines)


def write_results(path: str | Path, estimates: Iterable[Estimate]) -> None:
    """Writes a results CSV atomically (see :func:`format_results`)."""
    write_text(path, format_results(estimates))

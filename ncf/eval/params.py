"""Per-dataset evaluation parameters of bop_toolkit's dataset_params (docs/evaluation.md §9),
the BOP'19 thresholds, and the visible-fraction bins of our tables and plots."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncf.bop.records import VISIBILITY_DELTA_MM

VSD_DELTA_DEFAULT = VISIBILITY_DELTA_MM  # ITODD uses 5 mm
MAX_SYM_DISC_STEP = 0.01

# The BOP'19 thresholds (docs/evaluation.md §4, §7), built as the toolkit builds them
# (np.arange), so that 0.15 is 0.15000000000000002 here as there.
VSD_TAUS = [float(v) for v in np.arange(0.05, 0.51, 0.05)]  # fractions of the diameter
CORRECT_THRESHOLDS = [float(v) for v in np.arange(0.05, 0.51, 0.05)]  # VSD and MSSD / d
MSPD_THRESHOLDS = [float(v) for v in np.arange(5, 51, 5)]  # px at a 640-px-wide image

#: Five bins, as the paper's Fig. 3: the occlusion analyses.
VISIBILITY_EDGES = np.linspace(0.0, 1.0, 6)


@dataclass(frozen=True)
class DatasetParams:
    """What the evaluation needs to know about a dataset: the nominal test image size (the VSD
    renderer's canvas and the MSPD normalisation width), VSD's δ, and the objects that the "ad"
    error treats as symmetric."""

    width: int
    height: int
    vsd_delta: float = VSD_DELTA_DEFAULT
    symmetric_obj_ids: tuple[int, ...] = ()


DATASETS: dict[str, DatasetParams] = {
    "lm": DatasetParams(640, 480, VSD_DELTA_DEFAULT, (3, 7, 10, 11)),
    "lmo": DatasetParams(640, 480, VSD_DELTA_DEFAULT, (10, 11)),
    "tless": DatasetParams(720, 540, VSD_DELTA_DEFAULT, tuple(range(1, 31))),
    "tudl": DatasetParams(640, 480, VSD_DELTA_DEFAULT),
    "tyol": DatasetParams(640, 480, VSD_DELTA_DEFAULT),
    "ruapc": DatasetParams(640, 480, VSD_DELTA_DEFAULT),
    "icmi": DatasetParams(640, 480, VSD_DELTA_DEFAULT),
    "icbin": DatasetParams(640, 480, VSD_DELTA_DEFAULT, (1,)),
    "itodd": DatasetParams(1280, 960, 5.0),
    "hb": DatasetParams(640, 480, VSD_DELTA_DEFAULT, (6, 10, 11, 12, 13, 14, 18, 24, 29)),
    "ycbv": DatasetParams(640, 480, VSD_DELTA_DEFAULT, (1, 13, 14, 16, 18, 19, 20, 21)),
    "hope": DatasetParams(1920, 1080, VSD_DELTA_DEFAULT),
}


@dataclass(frozen=True)
class ResultName:
    """What a results file name ``METHOD_DATASET-SPLIT[-SPLITTYPE][_ANYTHING].csv`` says, read
    as bop_toolkit reads it (split on ``_``, the second part on ``-``)."""

    method: str
    dataset: str
    split: str
    split_type: str | None = None

    @property
    def split_folder(self) -> str:
        """The split's folder, e.g. ``test`` or ``test_primesense``."""
        return f"{self.split}_{self.split_type}" if self.split_type else self.split


def parse_result_filename(name: str) -> ResultName:
    """The parts of ``METHOD_DATASET-SPLIT[-SPLITTYPE][_ANYTHING].csv``.

    Raises:
        ValueError: the name does not follow the BOP convention.
    """
    stem = name.rsplit("/", 1)[-1].removesuffix(".csv")
    parts = stem.split("_")
    if len(parts) < 2 or "-" not in parts[1] or not parts[0]:
        raise ValueError(f"{name!r} is not METHOD_DATASET-SPLIT[_...].csv")
    pieces = parts[1].split("-")
    if not all(pieces[:2]):
        raise ValueError(f"{name!r} is not METHOD_DATASET-SPLIT[_...].csv")
    return ResultName(parts[0], pieces[0], pieces[1], pieces[2] if len(pieces) > 2 else None)

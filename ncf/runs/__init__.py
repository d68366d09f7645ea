"""The run folder: everything ``ncf train`` writes and everything inference reads.

    RUN/
      config.json          method, model config, training config, and per object what
                           inference needs (coordinate normalisation, depth range, model hash)
      weights.safetensors  the model's weights (metadata: the step)
      state.safetensors    the training state (:mod:`ncf.runs.state`): model, optimizer,
                           random generators, step and seconds, in one atomic file
      log.csv, val.csv     training losses and validation errors
      objects/             a BOP models folder of the run's objects: obj_XXXXXX.ply (copies of
                           the training models) and models_info.json (diameter, symmetries)

A run folder is self-contained: copied to another machine, it estimates, draws overlays and
resumes training without its training dataset. Runs kept side by side may instead share one
models folder (:meth:`Run.share_models`; config.json's ``models`` names it relative to the run),
as the shipped weights do, which then hold each model once. Weights and state are
safetensors: loading never unpickles anything. This package is the only one that knows the layout.

The modules: :mod:`~ncf.runs.folder` (the folder: :class:`Run`), :mod:`~ncf.runs.state` (the
training state), :mod:`~ncf.runs.records` (log.csv, val.csv), :mod:`~ncf.runs.resume` (what
resuming may change) and :mod:`~ncf.runs.weights` (float16 storage); their public names are
re-exported here, ``from ncf.runs import Run`` being the way in.
"""

from ncf.runs.folder import (
    CONFIG,
    FORMAT,
    OBJECTS,
    SHIPPED_MODELS,
    STATE,
    TEST_DEFAULTS,
    WEIGHTS,
    Run,
    RunObject,
    is_run_folder,
    vertices_digest,
)
from ncf.runs.records import append_csv, read_csv, rows_up_to
from ncf.runs.resume import (
    RESUMABLE_CHANGES,
    check_resume,
    checkpoint_step,
    first_training_change,
    kept_test_defaults,
)
from ncf.runs.state import TrainingState, load_weights
from ncf.runs.weights import FLOAT16_MAX, store_weights_in_float16

__all__ = [
    "CONFIG",
    "FLOAT16_MAX",
    "FORMAT",
    "OBJECTS",
    "RESUMABLE_CHANGES",
    "SHIPPED_MODELS",
    "STATE",
    "TEST_DEFAULTS",
    "WEIGHTS",
    "Run",
    "RunObject",
    "TrainingState",
    "append_csv",
    "check_resume",
    "checkpoint_step",
    "first_training_change",
    "is_run_folder",
    "kept_test_defaults",
    "load_weights",
    "read_csv",
    "rows_up_to",
    "store_weights_in_float16",
    "vertices_digest",
]

import numpy as np
import pytest
import torch

from ncf.config import ZoomSampleConfig
from ncf.datasets import query_cache
from ncf.datasets.query_cache import cache_key, load_or_build


def points(index: int):
    """Instance ``index``'s stand-in points: a count and values that depend on the index."""
    rng = np.random.default_rng([7, index])
    n = 5 + index % 3
    return (rng.normal(size=(n, 3)).astype(np.float32), rng.normal(size=(n, 3)).astype(np.float32),
            rng.normal(size=n).astype(np.float32))  # fmt: skip


def as_lists(cache):
    return [[a.tolist() for a in cache.of(i)] for i in range(len(cache))]


@pytest.fixture
def threads():
    before = torch.get_num_threads()
    yield torch.set_num_threads
    torch.set_num_threads(before)


def test_processes_build_what_one_builds_and_a_second_run_reads_it(tmp_path, monkeypatch,
                                                                   threads):  # fmt: skip
    monkeypatch.setattr(query_cache, "CHUNK", 4)  # several tasks for 150 instances
    expected = [[a.tolist() for a in points(i)] for i in range(150)]
    monkeypatch.setenv("NCF_CACHE", str(tmp_path / "one"))
    threads(1)
    assert as_lists(load_or_build("k", {}, 150, points)) == expected
    monkeypatch.setenv("NCF_CACHE", str(tmp_path / "two"))
    threads(2)
    seen = []
    built = load_or_build("k", {}, 150, points, lambda done, total: seen.append(done))
    assert as_lists(built) == expected and seen[-1] == 150
    folder = tmp_path / "two" / "zoom-queries" / "k"
    assert sorted(p.name for p in folder.iterdir()) == ["coords.npy", "key.json", "offsets.npy",
                                                        "pts.npy", "sdf.npy"]  # fmt: skip
    again = load_or_build("k", {}, 150, lambda i: pytest.fail("computed a cached instance"))
    assert as_lists(again) == expected
    assert isinstance(again.arrays["pts"], np.memmap)


def test_an_unwritable_cache_folder_keeps_the_points_in_memory(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("NCF_CACHE", str(blocker))
    cache = load_or_build("k", {}, 3, points)
    assert as_lists(cache) == [[a.tolist() for a in points(i)] for i in range(3)]


def test_the_key_changes_with_every_input_of_the_points():
    R, t = np.eye(3), np.array([0.0, 0.0, 500.0])
    base = cache_key([("a", R, t)], ZoomSampleConfig(), 0)[0]
    assert cache_key([("a", R, t)], ZoomSampleConfig(), 0)[0] == base
    others = [
        cache_key([("b", R, t)], ZoomSampleConfig(), 0),
        cache_key([("a", R, t + 1e-9)], ZoomSampleConfig(), 0),
        cache_key([("a", R, t)], ZoomSampleConfig(near_surface=512), 0),
        cache_key([("a", R, t)], ZoomSampleConfig(), 1),
        cache_key([("a", R, t), ("a", R, t)], ZoomSampleConfig(), 0),
    ]
    assert base not in {key for key, _ in others}
    assert cache_key([("a", R, t)], ZoomSampleConfig(per_view=512), 0)[0] == base  # drawn later

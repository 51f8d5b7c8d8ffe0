"""Atomic writes (vbi_env.io) and the cache home (vbi_env.cache)."""
import numpy as np
import pytest

from vbi_env import cache
from vbi_env.io import atomic_open, atomic_write_text


def test_atomic_write_replaces_and_a_failure_leaves_the_old_file(tmp_path):
    target = tmp_path / "sub" / "out.json"
    atomic_write_text(target, "old")
    assert target.read_text() == "old"
    with pytest.raises(RuntimeError):
        with atomic_open(target) as f:
            f.write("half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.json"]      # no temp file left


def test_cache_files_round_trip_and_corrupt_files_read_as_a_miss(tmp_path, monkeypatch):
    monkeypatch.setenv("VBI_CACHE_DIR", str(tmp_path))
    path = cache.cache_file("beam", {"spans": [1.0, 2.0], "format": 1})
    assert path.parent == tmp_path / "beam"
    assert path == cache.cache_file("beam", {"format": 1, "spans": [1.0, 2.0]})    # key order does not matter
    assert path != cache.cache_file("beam", {"format": 1, "spans": [1.0, 2.5]})
    assert cache.read_arrays(path) is None
    cache.write_arrays(path, {"omega": np.arange(3.0)})
    np.testing.assert_array_equal(cache.read_arrays(path)["omega"], [0.0, 1.0, 2.0])
    path.write_bytes(b"garbage")
    assert cache.read_arrays(path) is None


def test_memory_store_is_one_dict_per_name():
    assert cache.memory_store("bridges") is cache.memory_store("bridges")
    assert cache.memory_store("bridges") is not cache.memory_store("other")

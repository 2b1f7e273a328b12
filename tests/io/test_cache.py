"""The chunk cache: keys change with what changes the numbers, entries are atomic."""

import numpy as np

from granflow_cli.io.cache import ChunkCache, cache_dir_for, cache_key


def test_key_depends_on_values_settings_and_kind():
    arrays = {"ratio": np.array([-1.0, -2.0]), "eta": np.array([3.0, 3.0])}
    base = cache_key("points", {"n_y": 5}, arrays)
    assert base == cache_key("points", {"n_y": 5}, {k: v.copy() for k, v in arrays.items()})
    assert base != cache_key("points", {"n_y": 6}, arrays)
    assert base != cache_key("bvp", {"n_y": 5}, arrays)
    changed = dict(arrays, ratio=np.array([-1.0, -2.0000000000000004]))
    assert base != cache_key("points", {"n_y": 5}, changed)
    # the dtype is part of the key: the same numbers as float32 are a different input
    assert base != cache_key("points", {"n_y": 5}, dict(arrays, eta=arrays["eta"].astype("f4")))


def test_save_load_round_trip(tmp_path):
    cache = ChunkCache(tmp_path / "c")
    arrays = {"C": np.array([1.5, np.nan]), "status": np.array([0, 5], np.int8),
              "u": np.arange(6.0).reshape(2, 3), "alpha_star": np.asarray(1e-9)}
    cache.save("points", "abc", arrays, texts={"bvp_message": "ok"})
    loaded, texts = cache.load("points", "abc")
    assert set(loaded) == set(arrays) and texts == {"bvp_message": "ok"}
    for name in arrays:
        np.testing.assert_array_equal(loaded[name], arrays[name])
        assert loaded[name].dtype == arrays[name].dtype
    assert [p.name for p in cache.entries()] == ["points-abc.npz"]


def test_damaged_entry_is_dropped_not_trusted(tmp_path):
    cache = ChunkCache(tmp_path / "c")
    cache.save("points", "abc", {"C": np.ones(2)})
    cache.path("points", "abc").write_bytes(b"truncated")
    assert cache.load("points", "abc") is None
    assert not cache.path("points", "abc").exists()


def test_large_arrays_go_to_a_raw_file_beside_the_entry_and_come_back_bit_for_bit(tmp_path):
    from granflow_cli.io.cache import RAW_ABOVE

    cache = ChunkCache(tmp_path / "c")
    rng = np.random.default_rng(5)
    big = rng.normal(size=(4, RAW_ABOVE // 16, 3))       # 1.5 RAW_ABOVE of float64
    arrays = {"dense_c": big, "alpha_star": np.asarray(1e-9), "n": np.arange(3),
              "strided": big[:, ::7, 1]}
    cache.save("phi", "k1", arrays)
    side = sorted(p.name for p in (tmp_path / "c").glob("phi-k1.*.npy"))
    assert side == ["phi-k1.p_float64.npy"]        # the int64 group is small: in the .npz
    loaded, _ = cache.load("phi", "k1")
    for name in arrays:
        assert loaded[name].dtype == arrays[name].dtype
        np.testing.assert_array_equal(loaded[name], arrays[name])
    assert cache.entry_size(cache.path("phi", "k1")) > big.nbytes
    # an entry whose raw file is gone is recomputed, not trusted
    (tmp_path / "c" / "phi-k1.p_float64.npy").unlink()
    assert cache.load("phi", "k1") is None and not cache.has("phi", "k1")


def test_cache_dir_is_next_to_the_output(tmp_path):
    assert cache_dir_for(tmp_path / "out.nc") == tmp_path / "out.nc.cache"


def test_a_stashed_array_comes_back_with_its_entry_and_its_loss_means_a_recompute(tmp_path):
    cache = ChunkCache(tmp_path / "c")
    dense = np.random.default_rng(1).normal(size=5000)
    cache.stash("phi", "k1", "dense_values", dense)  # by the task, before the entry exists
    assert not cache.has("phi", "k1")
    cache.save("phi", "k1", {"alpha_star": np.asarray(1e-9)}, stashed=["dense_values"])
    loaded, _ = cache.load("phi", "k1")
    np.testing.assert_array_equal(loaded["dense_values"], dense)
    assert cache.entry_size(cache.path("phi", "k1")) > dense.nbytes
    # a worker that wrote it on another file system: the entry is recomputed
    (tmp_path / "c" / "phi-k1.dense_values.npy").unlink()
    assert cache.load("phi", "k1") is None and not cache.has("phi", "k1")

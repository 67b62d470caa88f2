"""numba's on-disk cache (runtime/__init__.py): a folder per version of the sources, the old ones pruned."""
import os
import time

import impactdamper.runtime as rt


def test_old_caches_are_pruned_to_the_most_recent_and_nothing_else_is_touched(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    base = tmp_path / "impactdamper"
    base.mkdir()
    now = time.time()
    for i in range(6):  # numba-old5 the most recently used
        d = base / f"numba-old{i}"
        d.mkdir()
        (d / "index").write_text("x")
        os.utime(d, (now - 100 * (6 - i),) * 2)
    mine = rt._cache_dir()
    mine.mkdir()
    (base / "notes").mkdir()  # not a cache of ours
    rt.prune_caches(keep=3)
    assert sorted(p.name for p in base.iterdir()) == sorted([mine.name, "numba-old4", "numba-old5", "notes"])


def test_a_cache_set_by_the_user_is_left_alone(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    (tmp_path / "impactdamper" / "numba-old").mkdir(parents=True)
    rt.prune_caches(keep=1)
    assert (tmp_path / "impactdamper" / "numba-old").is_dir()


def test_first_run_means_no_kernel_cached_yet(tmp_path, monkeypatch):
    import numba.core.config as cfg

    monkeypatch.setattr(cfg, "CACHE_DIR", str(tmp_path / "numba-x"))
    assert rt.first_run()
    (tmp_path / "numba-x").mkdir()
    assert rt.first_run()  # an empty folder holds nothing compiled
    (tmp_path / "numba-x" / "k.nbi").write_text("")
    assert not rt.first_run()

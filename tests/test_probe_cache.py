"""Probe caching: memory (ProbeCache.conversions) and disk (core/probe_store.py, keyed by the
file's content hash + settings, folder from HDRIBL_CACHE_DIR)."""
from __future__ import annotations

import glob
import os
import shutil

import numpy as np

from hdribl_addon.core import probe_store
from hdribl_addon.core.scene_data import ProbeRequest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED = sorted(glob.glob(os.path.join(ROOT, "probes", "*.exr")))


def _two_caches(path):
    from hdribl_addon.gpu import probe_gpu

    a = probe_gpu.ProbeCache()
    req = ProbeRequest(path=path, storage="RGBE8", cube_size=64)
    p1 = a.get(req)
    p1.ensure_irradiance("SH9")
    p2 = a.get(ProbeRequest(path=path, storage="RGBE8", cube_size=64, irradiance="CONVOLUTION"))
    p2.ensure_irradiance("CONVOLUTION")
    first = (a.conversions, a.decodes, p1 is p2)
    b = probe_gpu.ProbeCache()  # a new process would start like this: memory empty, disk warm
    q = b.get(req)
    q.ensure_irradiance("SH9")
    c = b.get(ProbeRequest(path=path, storage="FP16", cube_size=64))
    return first, (b.conversions, b.decodes), q.irradiance_error(), c is q


def test_memory_and_disk_cache(gpu_run, tmp_path, monkeypatch):
    monkeypatch.setenv("HDRIBL_CACHE_DIR", str(tmp_path / "cache"))
    path = str(tmp_path / "p.exr")
    shutil.copy(SHIPPED[0], path)
    before = dict(probe_store.STATS)
    first, second, error, same = gpu_run(_two_caches, path)
    assert first == (1, 1, True)  # irradiance method is not part of the key: one conversion
    assert second == (2, 0)  # two cubes built on the GPU (RGBE8, FP16), the file decoded 0 times
    assert not same  # another storage is another cube
    assert probe_store.STATS["disk_hits"] - before["disk_hits"] >= 2
    assert probe_store.STATS["irradiance_hits"] - before["irradiance_hits"] >= 1
    assert error["mean"] > 0  # SH9's estimate, computed on demand
    assert os.listdir(tmp_path / "cache")


def test_disk_key_follows_content_not_name(tmp_path, monkeypatch):
    monkeypatch.setenv("HDRIBL_CACHE_DIR", str(tmp_path / "cache"))
    a, b = str(tmp_path / "a.exr"), str(tmp_path / "b.exr")
    shutil.copy(SHIPPED[0], a)
    shutil.copy(SHIPPED[0], b)
    img_a, dec_a = probe_store.load(a, "AUTO", 256)
    img_b, dec_b = probe_store.load(b, "AUTO", 256)
    assert dec_a and not dec_b and img_a.key == img_b.key
    assert probe_store.load(a, "AUTO", 2048)[1]  # another latlong width: another entry
    shutil.copy(SHIPPED[1], a)  # same name, new content
    img_c, dec_c = probe_store.load(a, "AUTO", 256)
    assert dec_c and img_c.key != img_a.key
    assert np.array_equal(img_b.pixels, img_a.pixels)


def test_corrupt_entry_is_rebuilt_and_cache_can_be_off(tmp_path, monkeypatch):
    monkeypatch.setenv("HDRIBL_CACHE_DIR", str(tmp_path / "cache"))
    img, _ = probe_store.load(SHIPPED[2], "AUTO", 128)
    entry = probe_store._entry(img.key)
    with open(entry, "wb") as f:
        f.write(b"garbage")
    again, decoded = probe_store.load(SHIPPED[2], "AUTO", 128)
    assert decoded and np.array_equal(again.pixels, img.pixels)
    assert probe_store.load(SHIPPED[2], "AUTO", 128)[1] is False
    monkeypatch.setenv("HDRIBL_CACHE_DIR", "off")
    assert probe_store.cache_dir() is None
    assert probe_store.load(SHIPPED[2], "AUTO", 128)[1] is True

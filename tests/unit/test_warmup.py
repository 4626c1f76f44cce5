"""The cold-cache notice of ``flexfin run`` and the warmup command's parts
(no compiling here: the notice is tested on an index path that is absent)."""

from __future__ import annotations

from types import SimpleNamespace

from flexfin.cli import warmup
from flexfin.kernels import tree


def _with_index(monkeypatch, path):
    cache = SimpleNamespace(_cache_file=SimpleNamespace(_index_path=str(path)))
    monkeypatch.setattr(tree._walk_tree_serial, "_cache", cache, raising=False)


def test_notice_when_the_index_file_is_absent(monkeypatch, tmp_path):
    _with_index(monkeypatch, tmp_path / "absent.nbi")
    assert not warmup.kernels_cached()
    notice = warmup.compile_notice()
    assert notice.startswith("compiling flexfin's kernels once")
    assert "\n" not in notice


def test_no_notice_when_the_index_file_exists(monkeypatch, tmp_path):
    index = tmp_path / "kernel.nbi"
    index.write_bytes(b"")
    _with_index(monkeypatch, index)
    assert warmup.kernels_cached()
    assert warmup.compile_notice() is None


def test_no_notice_without_numba_private_cache_attributes(monkeypatch):
    monkeypatch.setattr(tree._walk_tree_serial, "_cache", None, raising=False)
    assert warmup.compile_notice() is None


def test_warmup_cases_are_bundled():
    from flexfin.studies.runner import examples_dir

    for name in warmup.WARMUP_CASES:
        assert (examples_dir() / name).is_file()

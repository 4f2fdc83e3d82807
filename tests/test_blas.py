"""Small dense linear algebra runs on one BLAS thread (no oversubscription); large is left alone."""

import pytest

from flexhub.lti import blas

threadpoolctl = pytest.importorskip("threadpoolctl")


def _blas_threads():
    return {i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"}


def test_small_problems_run_on_one_thread_and_large_ones_keep_theirs():
    before = _blas_threads()
    with blas.small_dense(20):
        assert _blas_threads() == {1}
    assert _blas_threads() == before
    with blas.small_dense(blas.SMALL + 1):
        assert _blas_threads() == before


def test_without_threadpoolctl_it_does_nothing(monkeypatch):
    monkeypatch.setattr(blas, "ThreadpoolController", None)
    before = _blas_threads()
    with blas.small_dense(20):
        assert _blas_threads() == before

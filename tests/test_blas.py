"""Small dense linear algebra runs on one BLAS thread (no oversubscription); large is left alone."""

import numpy as np
import pytest

from flexhub.lti import blas

threadpoolctl = pytest.importorskip("threadpoolctl")


def _blas_threads():
    np.dot(np.ones((2, 2)), np.ones((2, 2)))  # numpy's BLAS is loaded (run alone, it might not be)
    return {i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"}


def test_small_problems_run_on_one_thread_and_large_ones_keep_theirs():
    before = _blas_threads()
    with blas.small_dense(20):
        assert _blas_threads() == {1}
    assert _blas_threads() == before
    with blas.small_dense(blas.SMALL + 1):
        assert _blas_threads() == before


def test_one_thread_whatever_the_size_and_restored_after_an_error():
    before = _blas_threads()
    with pytest.raises(RuntimeError), blas.one_thread():
        assert _blas_threads() == {1}
        raise RuntimeError
    assert _blas_threads() == before


def test_without_threadpoolctl_it_does_nothing(monkeypatch):
    monkeypatch.setattr(blas, "ThreadpoolController", None)
    before = _blas_threads()
    with blas.small_dense(20):
        assert _blas_threads() == before
    with blas.one_thread():
        assert _blas_threads() == before

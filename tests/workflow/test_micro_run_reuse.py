"""The kept micro run (FASTSEGM_MICRO_RUN_DIR, conftest.micro_run): reused only from the same
sources, and read by one pytest-xdist worker."""

from __future__ import annotations

import json

from .conftest import STAMP, kept_run, pytest_collection_modifyitems, sources_digest


def test_a_kept_run_is_reused_only_with_its_sources_digest(tmp_path):
    digest = sources_digest()
    assert kept_run(tmp_path, digest) is None                      # no stamp: the run did not finish
    (tmp_path / STAMP).write_text(json.dumps({"sources": digest, "seconds": 153.4}))
    assert kept_run(tmp_path, digest) == 153.4
    assert kept_run(tmp_path, "0" * 64) is None                     # the workflow or package changed
    (tmp_path / STAMP).write_text("{not json")
    assert kept_run(tmp_path, digest) is None


class FakeItem:
    def __init__(self, *fixtures: str):
        self.fixturenames = fixtures
        self.markers = []

    def add_marker(self, marker):
        self.markers.append(marker.mark)


def test_the_tests_that_read_the_micro_run_share_one_xdist_group():
    reads, other = FakeItem("tmp_path", "micro_run"), FakeItem("tmp_path")
    pytest_collection_modifyitems([reads, other])
    assert [(m.name, m.args) for m in reads.markers] == [("xdist_group", ("micro_run",))]
    assert other.markers == []

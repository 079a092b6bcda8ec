"""The vendored SB3 test files are run by ``tests/test_sb3_upstream_buffers.py``, never collected here."""

collect_ignore_glob = ["test_*.py"]

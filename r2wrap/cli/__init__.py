"""The ``r2wrap`` command line."""

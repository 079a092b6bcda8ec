"""Tools for testing R² semantics in your own project (also a pytest plugin, see ``plugin``)."""

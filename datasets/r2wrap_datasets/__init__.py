"""The shipped expert datasets of r2wrap, as a Minari root: ``pip install "r2wrap[datasets]"``.

r2wrap finds them itself (``r2wrap.datasets.load("r2wrap/metaworld-reach-v3/expert-v0")``, through
``importlib.resources``). Plain Minari reads them with :data:`ROOT` as its datasets folder::

    MINARI_DATASETS_PATH=$(python -c "import r2wrap_datasets; print(r2wrap_datasets.ROOT)")

``ROOT/SHA256SUMS`` holds the files' checksums (``cd ROOT && sha256sum -c SHA256SUMS``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["ROOT"]

_HERE = Path(__file__).resolve().parent
#: The Minari root: ``SHA256SUMS`` and ``r2wrap/<suite>-<task>/expert-v<N>/data/``. Installed, it is the
#: package's ``minari/``; in the source tree, ``datasets/minari`` beside this package.
ROOT = _HERE / "minari" if (_HERE / "minari").is_dir() else _HERE.parent / "minari"

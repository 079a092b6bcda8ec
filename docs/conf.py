"""Sphinx configuration of the r2wrap documentation (furo, MyST Markdown, autodoc + napoleon).

Build: ``sphinx-build -W --keep-going -n -b html docs docs/_build/html`` (``make docs``).
No network is needed: there are no intersphinx inventories; third-party types that docstrings
and signatures name are listed in ``nitpick_ignore`` below instead.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
# Meta-World and PyBullet render nothing here; keep any GL probing headless.
os.environ.setdefault("MUJOCO_GL", "egl")

import r2wrap  # noqa: E402

project = "r2wrap"
author = "r2wrap contributors"
copyright = "r2wrap contributors"
release = version = r2wrap.__version__

sys.path.insert(0, str(DOCS / "_ext"))

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx_copybutton",
    "r2wrap_api",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_scripts", "TORCHRL.md", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

# --- MyST -----------------------------------------------------------------------------------
# No math extension: the few formulas are written in Unicode (and <sup>), so that pages render
# offline, without MathJax from a CDN.
myst_enable_extensions = ["colon_fence", "deflist", "attrs_inline", "attrs_block"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

# --- autodoc / napoleon ---------------------------------------------------------------------
autodoc_default_options = {"members": True, "show-inheritance": True, "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
autodoc_class_signature = "separated"
# The frameworks' docstrings (gymnasium.Env.step, ...) are not written for this site.
autodoc_inherit_docstrings = False
autodoc_type_aliases = {"ArrayLike": "ArrayLike", "NDArray": "NDArray"}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = False
add_module_names = False
python_use_unqualified_type_names = True

# --- HTML -----------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"r2wrap {release}"
html_static_path = ["_static"]
html_css_files = ["r2wrap.css"]
html_theme_options = {"source_repository": "", "navigation_with_keys": True}
copybutton_prompt_text = r"\$ |>>> |\.\.\. "
copybutton_prompt_is_regexp = True

# --- nitpicky -------------------------------------------------------------------------------
nitpicky = True
# No intersphinx offline: the types of the libraries r2wrap adapts to (and the standard library's)
# stay unlinked. r2wrap's own names are resolved by docs/_ext/r2wrap_api.py.
_THIRD_PARTY = (
    "numpy", "np", "torch", "tensordict", "torchrl", "gymnasium", "gym", "stable_baselines3", "minari",
    "metaworld", "pybullet", "pandas", "matplotlib", "ray", "collections", "typing", "pathlib", "os", "enum",
    "argparse", "dataclasses",
)  # fmt: skip
nitpick_ignore_regex = [
    (r"py:.*", rf"({'|'.join(_THIRD_PARTY)})(\..*)?"),
    (r"py:class", r"(ArrayLike|NDArray|Path|Callable|Iterable|Iterator|Mapping|Sequence|Any|ObsType|ActType)"),
]


# --- the changelog page -----------------------------------------------------------------------
CHANGELOG = ROOT / "CHANGELOG.md"


def _changelog_source(app: object, docname: str, source: list[str]) -> None:
    """``changelog`` includes the repository's CHANGELOG.md; without one it says so instead of failing."""
    if docname == "changelog" and not CHANGELOG.exists():
        source[0] = "# Changelog\n\nNo changes have been recorded yet.\n"


def setup(app: object) -> None:
    app.connect("source-read", _changelog_source)  # type: ignore[attr-defined]

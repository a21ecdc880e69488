"""Sphinx configuration of the evenergy documentation (``make docs``; built with ``-n -W``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(HERE / "_ext"))

from evenergy.version import __version__  # noqa: E402

project = "evenergy"
author = "the evenergy developers"
copyright = "the evenergy developers, MIT licence"
version = release = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from _static: the pages render equations without a network
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "cli_reference",
    "sphinx_gallery.gen_gallery",
    "vehicle_reference",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "tutorials/*.ipynb", "tutorials/*.py", "tutorials/*.zip"]
templates_path = ["_templates"]
root_doc = "index"
nitpicky = True

# autodoc / autosummary / numpydoc
autosummary_generate = True
autosummary_imported_members = False
autodoc_typehints = "none"  # the numpydoc sections carry the types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()
# Names that docstrings use in prose or type fields but that are not part of this documentation's API
# pages (third-party types, private helpers): silenced one by one, never by a blanket switch.
# Targets that docstrings name but that have no page of their own yet (internal helpers and constants of
# the layers); each is listed by name so that a new broken reference still fails the build.
nitpick_ignore = [
    ("py:class", "Cycle"),
    ("py:class", "LogFormatError"),
    ("py:class", "CurveModel"),
    ("py:class", "Trace"),
    ("py:class", "TripData"),
    ("py:class", "evenergy.realworld.validation.TemperatureModel"),
    ("py:data", "BASE_FEATURES"),
    ("py:data", "FORMATS"),
    ("py:data", "LIVE_MODE_SHARE"),
    ("py:data", "METRIC_KEYS"),
    ("py:data", "PARAMETERS"),
    ("py:data", "REC_COLUMNS"),
    ("py:data", "STEPS"),
    ("py:data", "SUM_COLUMNS"),
    ("py:data", "SURFACES"),
    ("py:func", "battery_power_bins"),
    ("py:func", "evenergy.cycles.get_cycle"),
    ("py:func", "evenergy.cycles.grade.grade_from_trace"),
    ("py:func", "evenergy.cycles.load_cycle_file"),
    ("py:func", "evenergy.engine.simulation.compile_vehicle"),
    ("py:func", "evenergy.realworld.logs.read_log"),
    ("py:func", "evenergy.units.battery_power_article_sign"),
    ("py:func", "evenergy.vehicle.load_vehicle"),
    ("py:func", "list_cycles"),
    ("py:func", "mechanical_power"),
    ("py:func", "preset_names"),
    ("py:func", "step_core"),
    ("py:func", "wheel_to_battery"),
    ("py:func", "write_calibration"),
    ("py:mod", "evenergy.dataset.build"),
    ("py:mod", "evenergy.engine.kernels"),
    ("py:mod", "evenergy.physics"),
    ("py:mod", "evenergy.predict.segment_kernels"),
    ("py:mod", "evenergy.vehicle.priors"),
]
nitpick_ignore_regex = [
    ("py:.*", r"(numpy|np|pandas|pd|pathlib|sklearn|pyarrow|dask|distributed|typing|collections)\..*"),
    ("py:.*", r"evenergy\..*\._.*"),
]

# MyST (BENCHMARKS.md, CHANGELOG.md are included from the repository root)
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header", "myst.xref_missing"]

# the tutorials: executed at every build, a failing script fails it
sphinx_gallery_conf = {
    "examples_dirs": [str(ROOT / "examples" / "tutorials")],
    "gallery_dirs": ["tutorials"],
    "filename_pattern": r"/tutorial_",
    "ignore_pattern": r"__init__\.py|make_data\.py",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "plot_gallery": "True",
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "remove_config_comments": True,
    "min_reported_time": 0,
}

html_theme = "alabaster"
html_title = f"evenergy {__version__}"
html_static_path: list[str] = []
html_theme_options = {"description": "EV trip energy and range prediction", "fixed_sidebar": True}

os.environ.setdefault("MPLBACKEND", "Agg")


def _public_alias(app, env, node, contnode):
    """A reference to a public entry point by the path of the module that defines it
    (``evenergy.predict.segments.predict_segments``) resolves to its page under ``evenergy.``."""
    import evenergy

    target = node.get("reftarget", "")
    name = target.rsplit(".", 1)[-1]
    if node.get("refdomain") != "py" or name not in evenergy.__all__ or target == f"evenergy.{name}":
        return None
    if "." in target and not target.startswith("evenergy."):
        return None
    return env.get_domain("py").resolve_xref(
        env, node["refdoc"], app.builder, node["reftype"], f"evenergy.{name}", node, contnode
    )


def setup(app):
    app.connect("missing-reference", _public_alias)

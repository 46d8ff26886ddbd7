"""Kept for ``notebooks/01_visual_sector.py`` until it reads its command from
:mod:`gava_lab.reporting.experiments`, where every command a notebook shows is now built from
``conf/`` (experiment files and multirun presets)."""

from gava_lab.reporting.experiments import SAMPLE_STORE

__all__ = ["SAMPLE_STORE"]

# MoCAD as released by its authors: STDAN-like .mat files (tracks of 9 rows, or 4 in some releases).
# The release does not state its length unit, so it must be given:
#   gava-lab preprocess dataset=mocad dataset.paths=raw/mocad dataset.units=metres
_target_: gava_lab.data.readers.mat.MoCADSource
name: mocad
paths: ???
layout: auto     # auto | stdan | stdan4
units: ???       # feet | metres

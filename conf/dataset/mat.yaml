# The peers' preprocessed files (CS-LSTM TrainSet/ValSet/TestSet.mat, STDAN/HLTP/BAT layout),
# MATLAB v5 or v7.3, layout detected from the file; the split of each file from its name:
#   gava-lab preprocess dataset=mat dataset.paths=raw/cslstm_mat
#   gava-lab preprocess dataset=mat 'dataset.paths={train: a/TrainSet.mat, val: a/ValSet.mat, test: a/TestSet.mat}'
_target_: gava_lab.data.readers.mat.MatSource
name: mat
paths: ???       # a folder, a list of files named Train*/Val*/Test*, or {train: ..., val: ..., test: ...}
layout: auto     # auto | cslstm | stdan | stdan4
units: feet      # feet (CS-LSTM, STDAN) | metres

# @package _global_
# Table I "as published": GAVA, STDAN and CS-LSTM predicting positions themselves (no constant-
# velocity prior, model/output_form=published), 3 seeds each; table1_models has the default form.
#   gava-lab train -m +multirun=table1_published
hydra:
  sweeper:
    params:
      experiment: table1_gava,table1_stdan,table1_cslstm
      model/output_form: published
      seed: 1,2,3

# Train a model on the default (simulated) data, test it and the baselines on the test split.
#   gava-lab train [experiment=table2_no_vm] [trainer=gpu] [seed=1] ...
#   resume: gava-lab train hydra.run.dir=<run dir> ckpt_path=last
# The main job is experiment table1_gava (GAVA, Table I); choose other models through their
# experiments (conf/experiment/), which name the run (task_name) and its place in the tables.
defaults:
  - paths: default
  - hydra: default
  - simulation: default
  - dataset: sumo
  - preprocessing: default
  - data: default
  - model: gava
  - model@baselines.constant_velocity: constant_velocity
  - trainer: cpu
  - callbacks: default
  - logger: default
  - _self_
  - experiment: table1_gava
  - recipe: balanced_clip_mse   # after the experiment: the training recipe of every model (conf/recipe/)
  # after the recipe: an experiment's own change to it, where it has one: conf/experiment_recipe/<experiment>.yaml
  - optional experiment_recipe: ${experiment}
  # after the recipe: a model's own recipe at a budget (+budget=campaign), where it has one:
  # conf/budget/model/<budget>_<model>.yaml, read by the campaigns and a single run alike
  - optional budget/model: ${oc.select:budget,none}_${model}

task_name: train   # set by every experiment: the run's experiment in the results registry
seed: 42
# null: fresh run; "last": <run_dir>/checkpoints/last.ckpt; "auto": last when it exists, else
# fresh (gava-lab campaign); or a checkpoint path. A resume with other settings than the
# checkpoint's is refused before anything is written (gava_lab.resume)
ckpt_path: null
hydra:
  callbacks:
    check_resume:
      _target_: gava_lab.cli.CheckResume
# false: fit and validate only, no test split (the recipe study); metrics.json has no test metrics
test: true

# shared by every model's test metrics (RMSE-by-speed bins); the visual-sector thresholds
metrics:
  speed_thresholds_kmh: ${oc.select:model.net.visual_matrix.speed_thresholds_kmh,null}
  min_k: null

# Where the reporting notebooks place the run (gava_lab.reporting.experiments): the paper
# tables it is a row (Table I) or column (Table II) of, each with its place there ({table:
# place}; one run may serve several tables), and its name there (our model names are the
# paper's). Set by the experiment files, the only home of table membership.
report:
  tables: {}
  row: ${model.name}
  # our dataset names (cfg.dataset.name) -> the paper's datasets; .mat files are the peers'
  # NGSIM releases
  paper_datasets: {ngsim: NGSIM, ngsim_us101: NGSIM, mat: NGSIM, highd: HighD, mocad: MoCAD}
  # how to run on each of the paper's datasets (data paths as in docs/datasets.md)
  dataset_overrides:
    NGSIM: dataset=ngsim_us101 'dataset.paths=[<NGSIM trajectory files>]'
    HighD: dataset=highd 'dataset.paths=[<highD data folder>]'
    MoCAD: dataset=mocad dataset.paths=<MoCAD folder> dataset.units=metres

paths:
  root_dir: ${oc.env:GAVA_LAB_HOME,.}
  data_dir: ${paths.root_dir}/data
  log_dir: ${paths.root_dir}/logs
  output_dir: ${hydra:runtime.output_dir}
simulation:
  name: default
  seed: 42
  duration_s: 810
  record_start_s: 60
  step_length_s: 0.1
  global_time_origin_ms: 1118846400000
  time_to_teleport_s: 300
  road:
    lanes: 5
    lane_width_m: 3.66
    speed_limit_mps: 29.06
    warmup_length_m: 700
    study_length_m: 600
    runout_length_m: 400
    onramp:
      enabled: true
      length_m: 250
      speed_limit_mps: 22.35
      auxiliary_lane_m: 300
    lane_drop:
      enabled: true
      lanes_dropped: 1
      distance_after_study_m: 150
  demand:
    arrivals: poisson
    depart_lanes: null
    depart_speed: max
    phases:
    - duration_s: 120
      mainline_vph_per_lane: 800
      onramp_vph: 200
    - duration_s: 150
      mainline_vph_per_lane: 2100
      onramp_vph: 1000
  vehicles:
    av_penetration: 0.3
    cacc_share: 0.5
    truck_share: 0.05
    motorcycle_share: 0.01
    types:
      car:
        car_follow_model: Krauss
        sumo_vclass: passenger
        lengths_m:
        - 4.2
        - 4.6
        - 5.0
        - 5.4
        width_m: 1.8
        attributes:
          accel: 2.6
          decel: 4.5
          emergencyDecel: 9.0
          sigma: 0.5
          sigmaStep: 1.0
          tau: 1.0
          minGap: 2.5
          speedFactor: normc(1.0,0.1,0.8,1.25)
          lcSpeedGain: 1.0
          lcKeepRight: 1.0
      truck:
        car_follow_model: Krauss
        sumo_vclass: truck
        lengths_m:
        - 9.0
        - 12.0
        - 15.0
        - 18.0
        width_m: 2.5
        attributes:
          accel: 1.1
          decel: 4.0
          emergencyDecel: 7.0
          sigma: 0.3
          sigmaStep: 1.0
          tau: 1.5
          minGap: 3.0
          maxSpeed: 25.0
          speedFactor: normc(0.95,0.05,0.85,1.05)
          lcSpeedGain: 0.3
      motorcycle:
        car_follow_model: Krauss
        sumo_vclass: motorcycle
        lengths_m:
        - 2.2
        width_m: 0.9
        attributes:
          accel: 4.0
          decel: 6.0
          emergencyDecel: 10.0
          sigma: 0.5
          sigmaStep: 1.0
          tau: 0.9
          minGap: 2.0
          speedFactor: normc(1.05,0.1,0.8,1.3)
      acc:
        car_follow_model: ACC
        sumo_vclass: passenger
        lengths_m:
        - 4.6
        - 5.0
        width_m: 1.8
        attributes:
          accel: 2.0
          decel: 4.5
          emergencyDecel: 9.0
          tau: 1.2
          minGap: 2.5
          speedFactor: normc(1.0,0.05,0.9,1.1)
          lcSpeedGain: 0.7
          lcKeepRight: 1.0
      cacc:
        car_follow_model: CACC
        sumo_vclass: passenger
        lengths_m:
        - 4.6
        - 5.0
        width_m: 1.8
        attributes:
          accel: 2.0
          decel: 4.5
          emergencyDecel: 9.0
          tau: 0.6
          tauCACCToACC: 1.2
          minGap: 2.5
          speedFactor: normc(1.0,0.05,0.9,1.1)
          lcSpeedGain: 0.7
          lcKeepRight: 1.0
  lane_change:
    duration_s: 3.0
    lateral_resolution_m: null
dataset:
  _target_: gava_lab.data.sources.SumoSource
  name: sumo
  simulation: ${simulation}
  out_dir: ${paths.data_dir}/sumo
preprocessing:
  detection_area:
    name: wide
    lanes_each_side: 2
    cells_behind: 7
    cells_ahead: 30
    cell_m: 4.572
  t_h: 30
  t_f: 50
  d_s: 2
  lat_window: 40
  lon_future: 50
  lon_past: 30
  braking_ratio: 0.8
  accelerating_ratio: 1.25
  split: vehicle_id
  split_fractions:
  - 0.7
  - 0.1
  - 0.2
data:
  _target_: gava_lab.data.datamodule.TrajectoryDataModule
  batch_size: 128
  eval_batch_size: 512
  features:
  - x
  - 'y'
  - speed
  - accel
  lon_classes: 2
  num_workers: 0
  seed: ${seed}
  mmap: true
  val_subset: 10240
  val_subset_seed: 0
  train_fraction: null
  train_subset_seed: null
  min_epoch_batches: null
model:
  net:
    interaction:
      _target_: gava_lab.modules.interaction.InteractionAwareModule
      conv_channels: 16
      hidden_size: 32
      time_stride: 1
      dt: 0.2
      speed_scale: 5.0
      accel_scale: 1.0
      lateral_speed_scale: 0.5
      maneuver_window: 5
      adjacency: lane_rank
      row_groups: 8
      min_group_rows: 256
    visual_matrix:
      _target_: gava_lab.modules.vision.AdaptiveVisualMatrix
      speed_thresholds_kmh:
      - 20
      - 50
      - 80
      central_radii_m:
      - 30
      - 50
      - 70
      - 90
      central_half_angles_deg:
      - 90.0
      - 75.0
      - 60.0
      - 45.0
      fringe_radius_factor: 1.5
      fringe_extra_half_angle_deg: 30.0
      central_weight: 1.0
      fringe_weight: 0.6660567321971269
      peripheral_weight: 0.46548605665539994
    node_features:
      _target_: gava_lab.modules.vision.FilteredNodes
    _target_: gava_lab.models.gava.GAVA
    _recursive_: false
    in_features: ${len:${data.features}}
    feature_names: ${data.features}
    d_model: 64
    n_heads: 4
    dropout: 0.1
    n_lon: ${data.lon_classes}
    scene_group_size: 32
    context:
      _target_: gava_lab.modules.context.ContextAwareModule
      embed_features: 32
      n_automation_types: 0
    vision:
      _target_: gava_lab.modules.vision.VisionAwareModule
      n_layers: 2
      nearby_radius_m: 8.982587637168757
      nearby_boost: 2.0
    priority:
      _target_: gava_lab.modules.priority.PriorityAwareModule
      n_layers: 1
      ff_factor: 2
      decoder_size: 64
    detection_area: ${preprocessing.detection_area}
    use_neighbours: true
  kinematic_prior: true
  output_scale: 10.0
  scheduler: null
  _target_: gava_lab.models.lit.TrajectoryPredictor
  name: GAVA (tuned sector)
  optimizer:
    _target_: torch.optim.Adam
    _partial_: true
    lr: 0.001
    weight_decay: 0.0
  lr_scales: {}
  scheduler_monitor: val/rmse_5s
  scheduler_interval: epoch
  loss:
    pretrain_epochs: 1
    teacher_forcing: true
    ce_weight: 3.0
    pretrain_ce: true
    mse_weight: 0.1
    ce_balance: 0.5
    mixture_nll: null
  metrics: ${metrics}
baselines:
  constant_velocity:
    _target_: gava_lab.models.lit.TrajectoryPredictor
    name: Constant velocity
    net:
      _target_: gava_lab.models.constant_velocity.ConstantVelocity
      window: 1
      acceleration: false
      sigma_m: 1.0
      n_lon: ${data.lon_classes}
    optimizer: null
    scheduler: null
    metrics: ${metrics}
trainer:
  _target_: lightning.pytorch.Trainer
  default_root_dir: ${paths.output_dir}
  accelerator: cpu
  devices: 1
  max_epochs: 4
  limit_train_batches: 500
  limit_val_batches: 1.0
  limit_test_batches: 1.0
  gradient_clip_val: 100.0
  gradient_clip_algorithm: norm
  log_every_n_steps: 20
  num_sanity_val_steps: 1
  deterministic: true
callbacks:
  model_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: ${paths.output_dir}/checkpoints
    filename: best
    monitor: val/rmse_5s
    mode: min
    save_top_k: 1
    save_last: false
    save_on_train_epoch_end: false
    auto_insert_metric_name: false
  last_checkpoint:
    _target_: gava_lab.callbacks.LastCheckpoint
    dirpath: ${paths.output_dir}/checkpoints
    every_n_train_steps: 200
  early_stopping: null
  progress_bar:
    _target_: gava_lab.progress.progress_bar
    refresh_rate: 25
  lr_monitor:
    _target_: lightning.pytorch.callbacks.LearningRateMonitor
    logging_interval: epoch
logger:
  csv:
    _target_: lightning.pytorch.loggers.CSVLogger
    save_dir: ${paths.output_dir}
    name: csv
    version: null
  tensorboard:
    _target_: lightning.pytorch.loggers.TensorBoardLogger
    save_dir: ${paths.output_dir}
    name: tensorboard
    version: ''
    default_hp_metric: false
task_name: visual_sector
seed: 3
ckpt_path: auto
test: true
metrics:
  speed_thresholds_kmh: ${oc.select:model.net.visual_matrix.speed_thresholds_kmh,null}
  min_k: null
report:
  tables: null
  row: ${model.name}
  paper_datasets:
    ngsim: NGSIM
    ngsim_us101: NGSIM
    mat: NGSIM
    highd: HighD
    mocad: MoCAD
  dataset_overrides:
    NGSIM: dataset=ngsim_us101 'dataset.paths=[<NGSIM trajectory files>]'
    HighD: dataset=highd 'dataset.paths=[<highD data folder>]'
    MoCAD: dataset=mocad dataset.paths=<MoCAD folder> dataset.units=metres

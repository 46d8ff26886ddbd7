hydra:
  run:
    dir: results/sector_confirm/tuned/seed3
  sweep:
    dir: ${paths.log_dir}/multiruns/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${task_name}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${task_name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: RUN
  searchpath:
  - file://results/optuna/visual_sector/conf
  callbacks:
    check_resume:
      _target_: gava_lab.cli.CheckResume
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.searchpath=[file://results/optuna/visual_sector/conf]
    - hydra.run.dir=results/sector_confirm/tuned/seed3
    - hydra.mode=RUN
    task:
    - +budget=campaign
    - experiment=best/visual_sector
    - seed=3
    - ckpt_path=auto
  job:
    name: ${task_name}
    chdir: false
    override_dirname: +budget=campaign,ckpt_path=auto,experiment=best/visual_sector,seed=3
    id: ???
    num: ???
    config_name: train
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: .
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: conf
      schema: file
      provider: main
    - path: results/optuna/visual_sector/conf
      schema: file
      provider: hydra.searchpath in command-line
    - path: ''
      schema: structured
      provider: schema
    output_dir: results/sector_confirm/tuned/seed3
    choices:
      budget: campaign
      recipe: balanced_clip_mse
      experiment: best/visual_sector
      logger: default
      callbacks: default
      trainer: cpu
      model@baselines.constant_velocity: constant_velocity
      model: gava
      model/scheduler: none
      model/output_form: kinematic_prior
      model/net: gava
      model/net/node_features: filtered
      model/net/visual_matrix: adaptive
      model/net/interaction: gava
      data: default
      preprocessing: default
      preprocessing/detection_area: wide
      dataset: sumo
      simulation: default
      hydra: default
      paths: default
      budget/model: campaign_gava
      experiment_recipe: best/visual_sector
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false

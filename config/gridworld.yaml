# GridWorld 5x5, 3 obstacles: the embedded default run (Table tab:hyper values).
# ROS 2 parameter-file format: the same file is read by `diseil run` (pydantic) and by
# every node through `--ros-args --params-file config/gridworld.yaml`.
/**:
  ros__parameters:
    task: gridworld
    obs: state
    method: diseil
    budget: 20            # B demonstrations, D = 1 per round, refit from scratch after each (m = 1)
    seed: 0
    d0_size: 3            # |D0|: validation success nearest 50 %, state and image averaged (paper: 20)
    rollouts_per_round: 60  # n fresh resets screened per round
    policy:
      hidden: 128
      train_steps: 400      # the fewest steps of a fit; with steps_per_sample, the schedule
      steps_per_sample: 10  # ... 10 steps per demonstration sample, from 400 up to 2000
      max_train_steps: 2000
      augment_symmetries: true  # the 8 rotations and reflections of the view (validation)
      batch_size: 64
      learning_rate: 0.003
      weight_decay: 0.0001
      threads: 1
    flag:
      eta_quantile: 0.99  # eta = this quantile of the training-loss distribution (Diff-DAgger rule)
      run_length: 2       # K consecutive steps above eta
    partition:
      min_to_cluster: 4
      k_cap: 6            # k_max = max(2, min(6, N - 1))
    memory:
      weight: 0.5         # lambda
      recency: 0.8        # gamma
      bandwidth: 1.0      # h, standardized units
    prescribe:
      kappa: 3
      j_max: 5
      prescriber: coverage  # SELECT or BRIDGE, the least covered by D (core.bridge)

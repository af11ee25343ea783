# Push-T from anywhere on the table (gym-pusht's own sampler, narrowed off the walls; horizon 300): the diffusion policy's settings and the loop's.
# ROS 2 parameter-file format, read by `diseil run` and by every node.
/**:
  ros__parameters:
    task: pusht
    obs: state
    method: diseil
    budget: 20            # B (Table 1)
    seed: 0
    d0_size: 40           # sweep-d0's choice (12 % on validation; 9 % at the paper's 20; none in the band)
    rollouts_per_round: 10  # fresh resets screened per round
    policy:               # the gates' auxiliary MLPs (the policy is the diffusion one)
      steps_per_sample: 0  # a fixed train_steps, as measured
      augment_symmetries: false  # no symmetries on a robot task
    diffusion:
      prediction: sample       # the clean chunk: 21 % wrong directions on the training states, against 50 % predicting the noise
      relative_actions: true   # the chunk relative to the pusher
      normalize_actions: true  # min-max per chunk step
      chunk: 8
      diffusion_steps: 50
      sampling_steps: 4
      hidden: 256
      train_steps: 5000
      batch_size: 128
      learning_rate: 0.001  # peak
      lr_schedule: cosine   # 250 warm-up steps, then cosine decay to 0 (Diffusion Policy's schedule)
      warmup_steps: 250
      threads: 1
    flag:
      eta_quantile: 0.99
      run_length: 2
    partition:
      min_to_cluster: 4
      k_cap: 6
    memory:
      weight: 0.5
      recency: 0.8
      bandwidth: 1.0
    prescribe:
      kappa: 3
      j_max: 5
      prescriber: representative

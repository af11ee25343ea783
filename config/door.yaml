# Door (robosuite, UR5e, horizon 300): the diffusion policy's settings and the loop's.
# ROS 2 parameter-file format, read by `diseil run` and by every node.
/**:
  ros__parameters:
    task: door
    obs: state
    method: diseil
    budget: 10            # B (the paper's robot figures use B = 20; B = 10 fits this CPU)
    seed: 0
    d0_size: 2            # |D0| from `diseil sweep-d0` (2: 58 %, 4: 64 %, 8: 69 %, 3 seeds; paper: 4)
    rollouts_per_round: 10  # fresh resets screened per round
    policy:               # the gates' auxiliary MLPs (the policy is the diffusion one)
      steps_per_sample: 0  # a fixed train_steps, as measured
      augment_symmetries: false  # no symmetries on a robot task
    diffusion:
      chunk: 8
      diffusion_steps: 50
      sampling_steps: 4
      hidden: 256
      train_steps: 5000    # 2000 left Lift at 0-27 % held-out success from 8 demonstrations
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

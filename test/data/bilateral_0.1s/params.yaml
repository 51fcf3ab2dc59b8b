'**':
  ros__parameters:
    ts: 0.001
    duration: 0.1
master_plant:
  ros__parameters:
    mass: 0.5
    damping: 0.1
    integrator: exact
    force_limit: 100.0
    position_min: -1.0
    position_max: 1.0
    publish_clock: true
    command_timeout: 0.05
    use_sim_time: false
    min_subscribers: 3
slave_plant:
  ros__parameters:
    mass: 0.5
    damping: 0.1
    integrator: exact
    force_limit: 100.0
    position_min: -1.0
    position_max: 1.0
    publish_clock: false
    command_timeout: 0.05
    use_sim_time: false
    min_subscribers: 3
bilateral_controller:
  ros__parameters:
    controller: modal
    kp: 900.0
    kv: 60.0
    observer_cutoff: 600.0
    reaction_observer_cutoff: 600.0
    modal_nominal_mass: 1.0
    modal_nominal_damping: 0.2
    virtual_mass: 0.5
    virtual_damping: 0.1
    force_sensing: rfob
    force_limit: 100.0
    channel_delay_steps: 0
    channel_jitter_steps: 0
    channel_loss: 0.0
    channel_seed: 0
    use_sim_time: true
operator:
  ros__parameters:
    stiffness: 300.0
    damping: 20.0
    profile: minimum_jerk
    amplitude: 0.04
    push_start: 0.2
    push_duration: 0.5
    return_start: 1.7
    return_duration: 0.5
    frequency: 1.0
    use_sim_time: true
environment:
  ros__parameters:
    enabled: true
    position: 0.02
    stiffness: 4000.0
    damping: 150.0
    use_sim_time: true

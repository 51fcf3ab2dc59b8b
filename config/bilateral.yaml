# The default bilateral experiment (paper Table I; docs/design.md, "Bilateral system"). SI units throughout.
# Loaded by every node with:  --ros-args --params-file config/bilateral.yaml
# and by `simulate` for the same experiment in one process.
/**:
  ros__parameters:
    ts: 0.001          # control period [s]; every loop message is stamped k*ts
    duration: 3.0      # simulated seconds; plants exit 0 after their last state

master_plant:
  ros__parameters:
    mass: 0.5          # J_m [kg]
    damping: 0.1       # D_m [N s/m]
    integrator: exact
    force_limit: 100.0 # [N]
    position_min: -1.0
    position_max: 1.0
    publish_clock: true
    command_timeout: 0.05  # free_running watchdog: older commands -> zero force [s]

slave_plant:
  ros__parameters:
    mass: 0.5          # J_s [kg]
    damping: 0.1       # D_s [N s/m]
    integrator: exact
    force_limit: 100.0
    position_min: -1.0
    position_max: 1.0
    publish_clock: false
    command_timeout: 0.05  # free_running watchdog: older commands -> zero force [s]

bilateral_controller:
  ros__parameters:
    controller: modal  # modal | position_symmetric | position_symmetric_dob | modal_cdob | modal_tdpa
    kp: 900.0          # [1/s^2]
    kv: 60.0           # [1/s]
    observer_cutoff: 600.0           # g [rad/s]
    reaction_observer_cutoff: 600.0  # [rad/s]
    modal_nominal_mass: 1.0          # J_vn = H2^T diag(J_n) H2 = 2 J_n [kg]
    modal_nominal_damping: 0.2       # D_vn [N s/m]
    virtual_mass: 0.5                # M_v [kg]
    virtual_damping: 0.1             # B_v [N s/m]
    force_sensing: rfob              # rfob | sensor
    force_limit: 100.0               # [N]
    # modal_cdob only (docs/cdob.md)
    cdob_cutoff: 100.0               # g of the CDOB's Q(s) [rad/s]
    cdob_kp: 3000.0                  # difference-mode gains [1/s^2], [1/s]
    cdob_kv: 0.0
    cdob_damping: 200.0              # damping of each device on its own velocity [N s/m]
    # Master-slave link (the controller is on the slave side; see hadamard_contact_ros/bilateral/channel.py).
    channel_delay_steps: 0           # one-way delay [control periods]; stable up to 39 (docs/reliability.md)
    channel_jitter_steps: 0          # extra one-way delay, uniform in 0..this [periods]
    channel_loss: 0.0                # probability a sample is lost [0, 0.95]
    channel_seed: 0                  # seed of the jitter/loss draws (deterministic per step)

operator:
  ros__parameters:
    stiffness: 300.0   # K_h [N/m]
    damping: 20.0      # B_h [N s/m]
    profile: minimum_jerk
    amplitude: 0.04    # [m]
    push_start: 0.2
    push_duration: 0.5
    return_start: 1.7
    return_duration: 0.5
    frequency: 1.0     # [Hz], sine profile

environment:
  ros__parameters:
    enabled: true
    position: 0.02     # wall surface [m]
    stiffness: 4000.0  # K_e [N/m]
    damping: 150.0     # B_e [N s/m]

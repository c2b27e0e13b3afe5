# PPR robot and the paper's task (Eq. 29), as a ROS 2 parameter file.
# The paper gives no masses or limits: these numbers are ours.
# Units: m, rad, s, kg, N. Angles are in RADIANS here (the xr-plan command
# line takes degrees). Every value is written as a float where the parameter
# is a double, as ROS 2 requires.
/**:
  ros__parameters:
    robot:
      m1: 2.0          # x carriage [kg]
      m2: 1.5          # y carriage [kg]
      m3: 1.0          # passive link [kg]
      l3: 1.0          # uniform bar [m]
      d: 0.5           # axis to centre of mass [m]
      I3: 0.08333333333333333   # m3 l3^2 / 12 [kg m^2]; K = 2/3 m
      g0: 0.0          # in-plane gravity [m/s^2]
      urdf_file: ''    # a URDF chain instead (e.g. urdf/ppr.urdf, config/rrr.yaml)
      branch: 1        # a chain's inverse-kinematics branch: sign of det J
    robot_description: ''   # URDF text of a chain (ROS convention); wins over urdf_file
    boundary:
      xi_s: -0.1       # CP acceleration along the link at start [m/s^2]
      xi_g: -0.1
      eta_s: 0.0
      eta_g: 0.0
    limits:
      position_min: [-1.0, -1.0]   # x, y [m]
      position_max: [3.0, 3.0]
      velocity: 4.0                # |x'|, |y'| [m/s]
      acceleration: 20.0           # |x''|, |y''| [m/s^2]
      force: 60.0                  # |f1|, |f2| [N]
      rho_min: 0.001               # |rho| lower bound [m/s^2]
      joint_acceleration: [20.0, 20.0]   # a chain's |q_a''| bounds (its URDF has the rest)
      singularity_min: 0.0         # a chain's |det J| lower bound
    frame_id: base_link            # frame of x, y (root link of urdf/ppr.urdf)

/**/planner:
  ros__parameters:
    task:
      start: [0.5, 1.0, 0.0]                  # x, y, theta (0 deg)
      goal: [1.5, 2.0, 0.7853981633974483]    # x, y, theta (45 deg)
    optimizer:
      mode: paper                 # paper: T only (the paper's method); fast: see below
      method: pso                 # paper mode: pso | scan | sqp | evolutionary
      passive_winding: exact
      safety_margin: 0.0          # paper mode: fraction of every limit kept free
      T_min: 1.0
      T_max: 60.0
      boundary_resolution: 1.0e-6
      seed: 0
      pso:
        particles: 24
        iterations: 40
        inertia: 0.6
        cognitive: 1.5
        social: 1.5
        tolerance: 1.0e-4
        stall_iterations: 7
      scan:
        step: 0.02
        resolution: 1.0e-6
      sqp:
        T0: 30.0
        max_iterations: 100
      evolutionary:
        popsize: 15
        max_iterations: 60
        tolerance: 1.0e-6
      fast:                       # T, xi_s, xi_g and the path shape (swarm + polish)
        shape_coefficients: 4     # free coefficients per flat output (degree 7 + n)
        shape_bound: 1.0          # |c_k| [m]: CP detour near s = k / (n - 1)
        xi_min: 0.02              # |xi_s|, |xi_g| range [m/s^2]
        xi_max: 10.0
        xi_sign: either           # common sign of xi_s, xi_g: negative | positive | either
        safety_margin: 0.03       # fraction of every limit kept free
        particles: 48
        iterations: 150
        stall_iterations: 30
        tolerance: 1.0e-4         # [s]
        polish_rounds: 200        # compass-search rounds cap
        time_budget_s: 0.0        # [s] swarm + polish wall time, then the best found (0: none)
    sampling:
      n_uniform: 200
      n_local: 21
    planner:
      start_delay_s: 0.5          # reference starts this long after publication
      state_timeout_s: 0.5        # older joint_states are stale
      rest_velocity_tol: 0.001    # |velocity| that counts as at rest
      diagnostics_period_s: 1.0
      separate_process: true      # plans in a child process, off the node's GIL
    replan:                       # new goals mid-motion, lost tracking (docs/replanning.md)
      plan_time_s: 0.3            # expected planning time before any is measured [s]
      plan_budget_s: 0.5          # fast-mode planning budget of a splice [s] (0: none)
      splice_margin_s: 0.2        # switch instant = now + expected planning time + this [s]
      tracking_error_m: 0.25      # position error that starts a recovery [m]
      tracking_error_rad: 0.5     # link angle error that starts a recovery [rad]
      goal_tolerance_m: 0.001     # after the motion + settle_s: off the goal by more [m]
      goal_tolerance_rad: 0.0017453292519943296   # ... or by more than 0.1 deg
      settle_s: 1.5
      held_speed_m_s: 0.002        # slower passive axis: held, plans start ahead
      max_recoveries: 3           # recovery plans per goal
      recovery_mode: fast         # recoveries and plans from a held robot
      held_rho_min: 0.05          # least |rho| of a plan from a held robot [m/s^2]
      held_lead_factor: 1.5       # lead of a plan from a held robot, x its longest recent plan
      recovery_interval_s: 1.0    # least time between two recoveries [s]

/**/controller:
  ros__parameters:
    controller:
      rate_hz: 200.0
      lockstep: false
      poles: [-1.0, -1.0, -1.0, -1.0]   # CP error dynamics [1/s]
      pole_time_product: 10.0           # short motions: poles sped up to |p| T >= 10
      hold_kp: 25.0
      hold_kd: 10.0
      rho_floor: 0.0001                 # smallest |rho| divided by [m/s^2]
      force_limit: 0.0                  # 0: no saturation in the controller
      zoh_compensation: true
      disturbance_gain: 1.0
      state_timeout_s: 0.1              # no new joint_states this long: fault, zero force
      wall_state_timeout_s: 2.0         # no joint_states on the steady clock: fault
      recovery_ramp_s: 0.5              # after a fault: hold effort ramped up over this
      rest_velocity_tol: 0.001          # |velocity| that counts as at rest after a fault
      rest_time_s: 0.2                  # at rest this long: ready for a new goal
      singularity_min: 0.001            # |det J| below this (URDF chain): fault, zero effort
      start_tolerance_m: 0.01
      start_tolerance_rad: 0.02
      start_rate_tolerance: 0.05        # robot rates vs the reference's start [m/s, rad/s]
      past_tolerance_s: 0.05
      diagnostics_period_s: 1.0
      splice_tolerance: 1.0e-6          # spliced start vs running reference at the switch
      replan_max_age_s: 2.0             # a re-plan from the measured state starts <= this ago
      actuation_lead_s: 0.02             # wall time: a command acts this long after its step
      preview_steps: 8                   # wall time: expected efforts sent beyond the command
      measurement_rate_hz: 50.0          # state + compensator sent to the planner [Hz]
      thread_priority: 50                # wall time: SCHED_FIFO priority (0: normal scheduling)

/**/plant:
  ros__parameters:
    plant:
      rate_hz: 200.0
      lockstep: false
      initial_state: [0.5, 1.0, 0.0]    # x, y, theta [m, m, rad]
      mass_scale: 1.0                   # plant masses / model masses (mismatch)
      substeps: 4
      position_noise: 0.0
      velocity_noise: 0.0
      noise_seed: 0
      command_timeout_s: 0.1
      force_limit: 120.0                # actuator saturation [N]
      max_step_s: 0.05
      end_stops: true                   # x, y stop at limits.position_min/max
      diagnostics_period_s: 1.0
      thread_priority: 50               # wall time: SCHED_FIFO priority (0: normal scheduling)

/**/visualizer:
  ros__parameters:
    visualizer:
      rate_hz: 20.0                     # most marker updates per second of joint_states time
      executed_path_length: 2000        # poses kept in executed paths (0: none)

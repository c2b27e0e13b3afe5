# RPR robot (urdf/rpr.urdf: turret, telescoping boom, passive link) and its task, as a ROS 2
# parameter file for the planner (offline: xr-plan --config config/rpr.yaml).
# The robot's masses, lengths, ranges, velocity and torque limits are in the
# URDF; acceleration limits and the regularity bound are here.
# Units: m, rad, s, kg, N m. Angles are in RADIANS here (the xr-plan command
# line takes degrees). The closed loop: xr-demo --config config/rpr.yaml, or
# ros2 launch xr_planner_ros closed_loop.launch.py robot:=rpr.
/**:
  ros__parameters:
    robot:
      urdf_file: urdf/rpr.urdf   # relative to the working directory or the package share
      branch: -1                 # positive boom extension (sign of det J)
      g0: 0.0                    # horizontal plane
    boundary:
      xi_s: -0.1
      xi_g: -0.1
      eta_s: 0.0
      eta_g: 0.0
    limits:
      joint_acceleration: [20.0, 20.0]   # |q1''| [rad/s^2], |q2''| [m/s^2]
      rho_min: 0.001                     # |rho| lower bound [m/s^2]
      singularity_min: 0.0               # q2 >= 0.3 m keeps |det J| = q2 >= 0.3 m

/**/planner:
  ros__parameters:
    task:
      start: [1.0, 0.0, 0.0]                  # passive axis x, y, theta (0 deg)
      goal: [0.0, 1.0, 1.5707963267948966]    # (90 deg): a quarter turn of the turret
    optimizer:
      mode: paper
      method: pso
      passive_winding: any        # the optimum needs a whole turn of the passive link
      safety_margin: 0.0
      T_min: 1.0
      T_max: 60.0
      boundary_resolution: 1.0e-6
      seed: 0
    replan:                       # new goals mid-motion, lost tracking (docs/replanning.md)
      plan_time_s: 0.3            # expected planning time before any is measured [s]
      plan_budget_s: 0.5          # fast-mode planning budget of a splice [s] (0: none)
      splice_margin_s: 0.2        # switch instant = now + expected planning time + this [s]
      tracking_error_m: 0.05      # position error that starts a recovery [m]
      tracking_error_rad: 0.5     # link angle error that starts a recovery [rad]
      goal_tolerance_m: 0.001     # after the motion + settle_s: off the goal by more [m]
      goal_tolerance_rad: 0.0017453292519943296   # ... or by more than 0.1 deg
      settle_s: 1.0
      max_recoveries: 3           # recovery plans per goal
      held_rho_min: 0.05          # least |rho| of a plan from a held robot [m/s^2]
      recovery_interval_s: 1.0    # least time between two recoveries [s]

/**/plant:
  ros__parameters:
    plant:
      # Joint positions (URDF order) that put the passive axis at task.start:
      # q1 [rad] q2 [m] theta [rad].
      initial_state: [0.0, 1.0, 0.0]
      force_limit: 120.0                # actuator saturation [N, N m]
      end_stops: true                   # active joints stop at the URDF's limits

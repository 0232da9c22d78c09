# Parameters of the toe_optimizer node (ros2 run toe_opt optimizer --ros-args --params-file ...)
toe_optimizer:
  ros__parameters:
    model: 9link               # 7link (rigid feet) or 9link (toe joints)
    height_m: 1.83             # subject height [m]
    mass_kg: 80.0              # subject mass [kg]
    nodes_per_domain: 11       # collocation points per gait domain (odd)
    max_iter: 3000             # IPOPT iteration limit
    cache_dir: ''              # '' = $ROS_HOME/toetune/solutions
    spring_catalogue: ''       # '' = the package's config/springs.yaml
    events_topic: /gait_events/events
    damping_nm_s_per_rad: 0.0  # damping reported with every setpoint
    speed_m_s: 0.0             # > 0: hold this walking speed [m/s]; 0: the paper's formulation
    sequence: paper            # contact sequence: paper, ho-after-lhs, ho-after-lts, ts-after-to or coincident

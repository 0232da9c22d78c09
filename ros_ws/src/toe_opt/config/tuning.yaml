# One parameter file for the tuning loop (toe_opt tuning.launch.py, scripts/run_pipeline).
gait_events:
  ros__parameters:
    mocap_topic: /mocap/markers
    plate_topics: [/force_plates/plate_0, /force_plates/plate_1]
    threshold_n: 20.0
toe_optimizer:
  ros__parameters:
    model: 9link
    height_m: 1.83
    mass_kg: 80.0
    nodes_per_domain: 11
    events_topic: /gait_events/events
gait_analysis:
  ros__parameters:
    subject: S1
    condition: '0.98'
    events_topic: /gait_events/events

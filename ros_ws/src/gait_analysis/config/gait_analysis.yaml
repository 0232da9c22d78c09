gait_events:
  ros__parameters:
    mocap_topic: /mocap/markers
    plate_topics: [/force_plates/plate_0, /force_plates/plate_1]
    threshold_n: 20.0
gait_analysis:
  ros__parameters:
    subject: S1
    condition: '0.98'

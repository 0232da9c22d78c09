cmake_minimum_required(VERSION 3.8)
project(toe_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Subject.msg"
  "msg/StiffnessSetpoint.msg"
  "msg/DeviceSpring.msg"
  "msg/StiffnessSchedule.msg"
  "msg/GaitEvent.msg"
  "msg/MarkerFrame.msg"
  "msg/ForcePlate.msg"
  "msg/ImpedanceState.msg"
  "msg/ImpedanceSchedule.msg"
  "msg/StrideTiming.msg"
  "srv/GetStiffness.srv"
  "srv/SetSubject.srv"
  "srv/RecordPreference.srv"
  "srv/GetStatistics.srv"
  "action/OptimizeStiffness.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
